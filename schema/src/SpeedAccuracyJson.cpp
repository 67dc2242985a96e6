#include "granular/schema/SpeedAccuracyJson.hpp"

#include <boost/json.hpp>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "granular/schema/NumberText.hpp"

namespace granular::schema {

namespace json = boost::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json::value plainNumber(double v) {
  return std::isfinite(v) ? json::value(v) : json::value(nullptr);
}

json::value number(double v, NumberSpelling spelling) {
  return spelling == NumberSpelling::Exact ? exactNumber(v) : plainNumber(v);
}

const json::object& objectAt(const json::value& v, const std::string& field) {
  if (!v.is_object()) throw std::invalid_argument(field + " must be an object");
  return v.get_object();
}

const json::value& at(const json::object& o, const char* key, const std::string& field) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr) throw std::invalid_argument(field + "." + key + " is missing");
  return *v;
}

double numberAt(const json::object& o, const char* key, const std::string& field) {
  return exactNumberFrom(at(o, key, field), field + "." + key);
}

bool boolAt(const json::object& o, const char* key, const std::string& field) {
  const json::value& v = at(o, key, field);
  if (!v.is_bool()) throw std::invalid_argument(field + "." + key + " must be true or false");
  return v.get_bool();
}

const json::array& arrayAt(const json::object& o, const char* key, const std::string& field) {
  const json::value& v = at(o, key, field);
  if (!v.is_array()) throw std::invalid_argument(field + "." + key + " must be an array");
  return v.get_array();
}

}  // namespace

json::value exactNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::string text;
  appendShortest(text, value);
  return json::value(text);
}

double exactNumberFrom(const json::value& value, const std::string& field) {
  if (value.is_null()) return kNaN;
  if (value.is_number()) return value.to_number<double>();
  if (!value.is_string()) throw std::invalid_argument(field + " must be a number");
  const json::string& s = value.get_string();
  if (s == "nan") return kNaN;
  if (s == "inf") return std::numeric_limits<double>::infinity();
  if (s == "-inf") return -std::numeric_limits<double>::infinity();
  double v = 0.0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
    throw std::invalid_argument(field + " = \"" + std::string(s) + "\" is not a number");
  }
  return v;
}

json::value stabilityMapToJson(const StabilityMap& map, NumberSpelling spelling) {
  const auto n = [&](double v) { return number(v, spelling); };
  json::array laws;
  for (const auto& law : map.laws) {
    json::array points, boundaries;
    for (const auto& p : law.points) {
      json::object o{
          {"dt_fraction", n(p.dtFraction)},
          {"gamma_dt", n(p.gammaDt)},
          {"refused", p.refused},
          {"restitution", n(p.restitution)},
          {"restitution_reference", n(p.restitutionReference)},
          {"restitution_error", n(p.restitutionError)},
          {"energy_growth", std::isinf(p.energyGrowth) && spelling == NumberSpelling::Json
                                ? json::value("inf")
                                : n(p.energyGrowth)},
          {"stopped", p.stopped},
          {"collision_stopped", p.collisionStopped}};
      if (p.stopped || p.collisionStopped || p.refused) o["diagnostic"] = p.diagnostic;
      points.push_back(std::move(o));
    }
    for (const auto& b : law.boundaries) {
      boundaries.push_back(json::object{{"gamma_dt", n(b.gammaDt)},
                                        {"restitution_error_1pct", n(b.restitution1)},
                                        {"restitution_error_10pct", n(b.restitution10)},
                                        {"energy_grows", n(b.energyGrows)},
                                        {"blow_up", n(b.blowUp)},
                                        {"refused", n(b.refused)},
                                        {"analytic", n(b.analytic)}});
    }
    laws.push_back(json::object{{"law", contactLawName(law.law)},
                                {"kn", n(law.kn)},
                                {"dt_unit", n(law.dtUnit)},
                                {"reference_overlap", n(law.referenceOverlap)},
                                {"impact_speed", n(law.impactSpeed)},
                                {"boundaries", boundaries},
                                {"points", points}});
  }
  return json::object{{"dt_fraction_of", "2/omega of the undamped two-body mode"},
                      {"energy_threshold", n(map.energyThreshold)},
                      {"periods", map.periods},
                      {"overlap_bound", n(map.overlapBound)},
                      {"laws", laws}};
}

StabilityMap stabilityMapFromJson(const json::value& value) {
  const std::string root = "stability_map";
  const json::object& o = objectAt(value, root);
  StabilityMap map;
  map.energyThreshold = numberAt(o, "energy_threshold", root);
  const json::value& periods = at(o, "periods", root);
  if (!periods.is_int64()) throw std::invalid_argument(root + ".periods must be an integer");
  map.periods = static_cast<int>(periods.get_int64());
  map.overlapBound = numberAt(o, "overlap_bound", root);
  const json::array& laws = arrayAt(o, "laws", root);
  for (std::size_t k = 0; k < laws.size(); ++k) {
    const std::string lf = root + ".laws[" + std::to_string(k) + "]";
    const json::object& l = objectAt(laws[k], lf);
    StabilityLaw law;
    const json::value& name = at(l, "law", lf);
    if (!name.is_string()) throw std::invalid_argument(lf + ".law must be a string");
    if (!parseContactLaw(std::string(name.get_string()), law.law)) {
      throw std::invalid_argument(lf + ".law = \"" + std::string(name.get_string()) +
                                  "\" is not a contact law");
    }
    law.kn = numberAt(l, "kn", lf);
    law.dtUnit = numberAt(l, "dt_unit", lf);
    law.referenceOverlap = numberAt(l, "reference_overlap", lf);
    law.impactSpeed = numberAt(l, "impact_speed", lf);
    const json::array& points = arrayAt(l, "points", lf);
    for (std::size_t j = 0; j < points.size(); ++j) {
      const std::string pf = lf + ".points[" + std::to_string(j) + "]";
      const json::object& p = objectAt(points[j], pf);
      StabilityPoint point;
      point.dtFraction = numberAt(p, "dt_fraction", pf);
      point.gammaDt = numberAt(p, "gamma_dt", pf);
      point.refused = boolAt(p, "refused", pf);
      point.restitution = numberAt(p, "restitution", pf);
      point.restitutionReference = numberAt(p, "restitution_reference", pf);
      point.restitutionError = numberAt(p, "restitution_error", pf);
      point.energyGrowth = numberAt(p, "energy_growth", pf);
      point.stopped = boolAt(p, "stopped", pf);
      point.collisionStopped = boolAt(p, "collision_stopped", pf);
      if (const json::value* d = p.if_contains("diagnostic"); d && d->is_string()) {
        point.diagnostic = std::string(d->get_string());
      }
      law.points.push_back(std::move(point));
    }
    const json::array& boundaries = arrayAt(l, "boundaries", lf);
    for (std::size_t j = 0; j < boundaries.size(); ++j) {
      const std::string bf = lf + ".boundaries[" + std::to_string(j) + "]";
      const json::object& b = objectAt(boundaries[j], bf);
      StabilityBoundaries row;
      row.gammaDt = numberAt(b, "gamma_dt", bf);
      row.restitution1 = numberAt(b, "restitution_error_1pct", bf);
      row.restitution10 = numberAt(b, "restitution_error_10pct", bf);
      row.energyGrows = numberAt(b, "energy_grows", bf);
      row.blowUp = numberAt(b, "blow_up", bf);
      row.refused = numberAt(b, "refused", bf);
      row.analytic = numberAt(b, "analytic", bf);
      law.boundaries.push_back(row);
    }
    map.laws.push_back(std::move(law));
  }
  return map;
}

}  // namespace granular::schema
