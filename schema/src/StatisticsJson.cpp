#include "granular/schema/StatisticsJson.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "granular/schema/StatisticJson.hpp"

namespace granular::schema {
namespace json = boost::json;

namespace json_fields {

json::value number(double v) { return std::isfinite(v) ? json::value(v) : json::value(nullptr); }

json::array numbers(const std::vector<double>& v) {
  json::array out;
  out.reserve(v.size());
  for (double x : v) out.push_back(number(x));
  return out;
}

json::array counts(const std::vector<std::size_t>& v) {
  json::array out;
  out.reserve(v.size());
  for (std::size_t x : v) out.push_back(static_cast<std::uint64_t>(x));
  return out;
}

void badField(const std::string& field, const char* what) {
  throw std::invalid_argument("statistics JSON: " + field + " " + what);
}

const json::object& objectAt(const json::value& v, const std::string& field) {
  if (!v.is_object()) badField(field, "must be an object");
  return v.get_object();
}

namespace {

double toNumber(const json::value& v, const std::string& field) {
  if (v.is_null()) return kNotANumber;
  if (v.is_double()) return v.get_double();
  if (v.is_int64()) return static_cast<double>(v.get_int64());
  if (v.is_uint64()) return static_cast<double>(v.get_uint64());
  badField(field, "must be a number or null");
}

}  // namespace

double numberOr(const json::object& o, const char* key, const std::string& where, double fallback) {
  const json::value* v = o.if_contains(key);
  return v ? toNumber(*v, where + "." + key) : fallback;
}

std::size_t countOr(const json::object& o, const char* key, const std::string& where) {
  const double v = numberOr(o, key, where, 0.0);
  if (!(v >= 0.0)) badField(where + "." + key, "must be a count >= 0");
  return static_cast<std::size_t>(v);
}

std::vector<double> numbersAt(const json::object& o, const char* key, const std::string& where) {
  std::vector<double> out;
  const json::value* v = o.if_contains(key);
  if (!v) return out;
  if (!v->is_array()) badField(where + "." + key, "must be an array");
  for (const json::value& x : v->get_array()) out.push_back(toNumber(x, where + "." + key));
  return out;
}

std::vector<std::size_t> countsAt(const json::object& o, const char* key,
                                  const std::string& where) {
  std::vector<std::size_t> out;
  for (double x : numbersAt(o, key, where)) {
    if (!(x >= 0.0)) badField(where + "." + key, "must hold counts >= 0");
    out.push_back(static_cast<std::size_t>(x));
  }
  return out;
}

std::string stringOr(const json::object& o, const char* key) {
  const json::value* v = o.if_contains(key);
  return v && v->is_string() ? std::string(v->get_string()) : std::string();
}

}  // namespace json_fields

namespace {

using namespace json_fields;

json::object toJson(const ForceLawFit& fit) {
  json::object o;
  o["method"] = fit.method;
  o["a"] = number(fit.a);
  o["b"] = number(fit.b);
  o["beta"] = number(fit.beta);
  o["stderr"] = json::object{
      {"a", number(fit.aStderr)}, {"b", number(fit.bStderr)}, {"beta", number(fit.betaStderr)}};
  o["deviance_per_dof"] = number(fit.deviancePerDof);
  o["reduced_chi_square"] = number(fit.reducedChiSquare);
  o["dof"] = static_cast<std::uint64_t>(fit.degreesOfFreedom);
  o["bins"] = static_cast<std::uint64_t>(fit.bins);
  o["range"] = json::array{number(fit.fMin), number(fit.fMax)};
  o["converged"] = fit.converged;
  o["solver_status"] = fit.solverStatus;
  o["evaluations"] = static_cast<std::uint64_t>(fit.evaluations);
  return o;
}

// {"f", "p", "fit"} (fit null and fit_skipped when there is none) and p_stderr, counts,
// bin_width, samples, overflow, mean_force, mean_normalised, normalisation, partial (the
// partial set only)
json::object toJson(const ForceDistribution& d) {
  json::object o;
  o["f"] = numbers(d.f);
  o["p"] = numbers(d.p);
  if (d.fit) {
    o["fit"] = toJson(*d.fit);
  } else {
    o["fit"] = nullptr;
    o["fit_skipped"] = d.fitSkipped;
  }
  o["p_stderr"] = numbers(d.pStderr);
  o["counts"] = counts(d.counts);
  o["bin_width"] = number(d.binWidth);
  o["samples"] = static_cast<std::uint64_t>(d.samples);
  o["overflow"] = static_cast<std::uint64_t>(d.overflow);
  o["mean_force"] = number(d.meanForce);
  o["mean_normalised"] = number(d.meanNormalised);
  o["normalisation"] = d.normalisation;
  if (d.partial) {
    o["partial"] = json::object{{"excluded", static_cast<std::uint64_t>(d.partial->excluded)},
                                {"excluded_fraction", number(d.partial->excludedFraction)},
                                {"bulk_mean_force", number(d.partial->bulkMeanForce)}};
  }
  return o;
}

ForceLawFit fitFromJson(const json::object& o, const std::string& where) {
  ForceLawFit fit;
  fit.method = stringOr(o, "method");
  fit.a = numberOr(o, "a", where);
  fit.b = numberOr(o, "b", where);
  fit.beta = numberOr(o, "beta", where);
  if (const json::value* e = o.if_contains("stderr")) {
    const json::object& s = objectAt(*e, where + ".stderr");
    fit.aStderr = numberOr(s, "a", where + ".stderr");
    fit.bStderr = numberOr(s, "b", where + ".stderr");
    fit.betaStderr = numberOr(s, "beta", where + ".stderr");
  }
  fit.deviancePerDof = numberOr(o, "deviance_per_dof", where);
  fit.reducedChiSquare = numberOr(o, "reduced_chi_square", where);
  fit.degreesOfFreedom = countOr(o, "dof", where);
  fit.bins = countOr(o, "bins", where);
  const std::vector<double> range = numbersAt(o, "range", where);
  if (range.size() == 2) {
    fit.fMin = range[0];
    fit.fMax = range[1];
  }
  if (const json::value* c = o.if_contains("converged"); c && c->is_bool())
    fit.converged = c->get_bool();
  fit.solverStatus = static_cast<int>(numberOr(o, "solver_status", where, 0.0));
  fit.evaluations = countOr(o, "evaluations", where);
  return fit;
}

ForceDistribution distributionFromJson(const json::object& o, const std::string& where) {
  ForceDistribution d;
  d.f = numbersAt(o, "f", where);
  d.p = numbersAt(o, "p", where);
  if (d.f.size() != d.p.size()) badField(where + ".p", "must have the length of f");
  d.pStderr = numbersAt(o, "p_stderr", where);
  d.counts = countsAt(o, "counts", where);
  d.binWidth = numberOr(o, "bin_width", where, 0.0);
  d.samples = countOr(o, "samples", where);
  d.overflow = countOr(o, "overflow", where);
  d.meanForce = numberOr(o, "mean_force", where);
  d.meanNormalised = numberOr(o, "mean_normalised", where);
  d.normalisation = stringOr(o, "normalisation");
  if (const json::value* fit = o.if_contains("fit"); fit && !fit->is_null())
    d.fit = fitFromJson(objectAt(*fit, where + ".fit"), where + ".fit");
  d.fitSkipped = stringOr(o, "fit_skipped");
  if (const json::value* p = o.if_contains("partial")) {
    const json::object& c = objectAt(*p, where + ".partial");
    PartialCut cut;
    cut.excluded = countOr(c, "excluded", where + ".partial");
    cut.excludedFraction = numberOr(c, "excluded_fraction", where + ".partial");
    cut.bulkMeanForce = numberOr(c, "bulk_mean_force", where + ".partial");
    d.partial = cut;
  }
  return d;
}

/// Sets a value at a dotted path inside a nested object, creating the objects on the way.
json::object& nestedObject(json::object& root, const std::string& dottedParent) {
  json::object* node = &root;
  std::size_t start = 0;
  while (start < dottedParent.size()) {
    const std::size_t dot = dottedParent.find('.', start);
    const std::string key =
        dottedParent.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    json::value& child = (*node)[key];
    if (!child.is_object()) child = json::object{};
    node = &child.get_object();
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return *node;
}

std::pair<std::string, std::string> splitLast(const std::string& dotted) {
  const std::size_t dot = dotted.rfind('.');
  if (dot == std::string::npos) return {std::string(), dotted};
  return {dotted.substr(0, dot), dotted.substr(dot + 1)};
}

}  // namespace

json::object toJson(const PackingScalars& s, const json::object& runFacts) {
  json::object o;
  o["n"] = static_cast<std::uint64_t>(s.n);
  o["phi_bulk"] = number(s.phiBulk);
  o["z_mean"] = number(s.zMean);
  o["z_mean_no_rattlers"] = number(s.zMeanNoRattlers);
  o["height"] = number(s.height);
  o["contacts"] = static_cast<std::uint64_t>(s.contacts);
  o["wall_contacts"] = static_cast<std::uint64_t>(s.wallContacts);
  o["coulomb_fraction"] = number(s.coulombFraction);
  o["rattler_fraction"] = number(s.rattlerFraction);
  o["bulk_z"] = json::array{number(s.bulkZMin), number(s.bulkZMax)};
  o["bulk_particles"] = static_cast<std::uint64_t>(s.bulkParticles);
  o["bulk_contacts"] = static_cast<std::uint64_t>(s.bulkContacts);
  if (!runFacts.empty()) {
    for (const auto& [key, value] : runFacts) o[key] = value;
  } else if (s.run) {
    o["settled"] = s.run->settled;
    o["settle_criterion"] = s.run->settleCriterion;
    o["time"] = number(s.run->time);
    o["frozen"] = static_cast<std::uint64_t>(s.run->frozen);
  } else {
    return o;
  }
  o["mean_overlap"] = s.meanOverlap;
  o["max_overlap"] = s.maxOverlap;
  return o;
}

PackingScalars packingScalarsFromJson(const json::object& o) {
  PackingScalars p;
  const std::string w = "packing";
  p.n = countOr(o, "n", w);
  p.phiBulk = numberOr(o, "phi_bulk", w);
  p.zMean = numberOr(o, "z_mean", w);
  p.zMeanNoRattlers = numberOr(o, "z_mean_no_rattlers", w);
  p.height = numberOr(o, "height", w);
  p.contacts = countOr(o, "contacts", w);
  p.wallContacts = countOr(o, "wall_contacts", w);
  p.coulombFraction = numberOr(o, "coulomb_fraction", w);
  p.rattlerFraction = numberOr(o, "rattler_fraction", w);
  const std::vector<double> bulk = numbersAt(o, "bulk_z", w);
  if (bulk.size() == 2) {
    p.bulkZMin = bulk[0];
    p.bulkZMax = bulk[1];
  }
  p.bulkParticles = countOr(o, "bulk_particles", w);
  p.bulkContacts = countOr(o, "bulk_contacts", w);
  p.meanOverlap = numberOr(o, "mean_overlap", w, 0.0);
  p.maxOverlap = numberOr(o, "max_overlap", w, 0.0);
  if (const json::value* settled = o.if_contains("settled")) {
    if (!settled->is_bool()) badField(w + ".settled", "must be true or false");
    RunFacts run;
    run.settled = settled->get_bool();
    run.settleCriterion = stringOr(o, "settle_criterion");
    run.time = numberOr(o, "time", w);
    run.frozen = countOr(o, "frozen", w);
    p.run = run;
  }
  return p;
}

// ---- the first set of statistics: their entries -------------------------------------------

namespace {

/// The entry of a P(f) statistic held in the member Slot of Statistics.
#define GRANULAR_DISTRIBUTION_JSON(id, key)                                                  \
  const StatisticJsonEntry& id##Json() {                                                     \
    static const StatisticJsonEntry entry{                                                   \
        key,                                                                                 \
        [](const Statistics& s, json::object& block) {                                       \
          if (s.id) block[key] = toJson(*s.id);                                              \
        },                                                                                   \
        [](const json::object& block, Statistics& s) {                                       \
          if (const json::value* v = block.if_contains(key))                                 \
            s.id = distributionFromJson(objectAt(*v, "statistics." key), "statistics." key); \
        }};                                                                                  \
    return entry;                                                                            \
  }

}  // namespace

GRANULAR_DISTRIBUTION_JSON(pfn, "pfn")
GRANULAR_DISTRIBUTION_JSON(pfnPartial, "pfn_partial")
GRANULAR_DISTRIBUTION_JSON(pft, "pft")
GRANULAR_DISTRIBUTION_JSON(pfnBase, "pfn_base")
GRANULAR_DISTRIBUTION_JSON(pfnWall, "pfn_wall")
#undef GRANULAR_DISTRIBUTION_JSON

// {"r", "normal", "tangential", "pairs", "bin_width"}
const StatisticJsonEntry& forceCorrelationJson() {
  static const StatisticJsonEntry entry{
      "force_correlation",
      [](const Statistics& s, json::object& block) {
        if (!s.forceCorrelation) return;
        const ForceCorrelation& c = *s.forceCorrelation;
        block["force_correlation"] = json::object{{"r", numbers(c.r)},
                                                  {"normal", numbers(c.normal)},
                                                  {"tangential", numbers(c.tangential)},
                                                  {"pairs", counts(c.pairs)},
                                                  {"bin_width", number(c.binWidth)}};
      },
      [](const json::object& block, Statistics& s) {
        const json::value* v = block.if_contains("force_correlation");
        if (!v) return;
        const std::string w = "statistics.force_correlation";
        const json::object& c = objectAt(*v, w);
        ForceCorrelation fc;
        fc.r = numbersAt(c, "r", w);
        fc.normal = numbersAt(c, "normal", w);
        fc.tangential = numbersAt(c, "tangential", w);
        fc.pairs = countsAt(c, "pairs", w);
        fc.binWidth = numberOr(c, "bin_width", w, 0.0);
        s.forceCorrelation = std::move(fc);
      }};
  return entry;
}

// {"r", "g", "bin_width", "points", "density", "method"}
const StatisticJsonEntry& contactRdfJson() {
  static const StatisticJsonEntry entry{"contact_rdf",
                                        [](const Statistics& s, json::object& block) {
                                          if (!s.contactRdf) return;
                                          const ContactRdf& r = *s.contactRdf;
                                          block["contact_rdf"] = json::object{
                                              {"r", numbers(r.r)},
                                              {"g", numbers(r.g)},
                                              {"bin_width", number(r.binWidth)},
                                              {"points", static_cast<std::uint64_t>(r.points)},
                                              {"density", number(r.density)},
                                              {"method", r.method}};
                                        },
                                        [](const json::object& block, Statistics& s) {
                                          const json::value* v = block.if_contains("contact_rdf");
                                          if (!v) return;
                                          const std::string w = "statistics.contact_rdf";
                                          const json::object& c = objectAt(*v, w);
                                          ContactRdf rdf;
                                          rdf.r = numbersAt(c, "r", w);
                                          rdf.g = numbersAt(c, "g", w);
                                          rdf.binWidth = numberOr(c, "bin_width", w, 0.0);
                                          rdf.points = countOr(c, "points", w);
                                          rdf.density = numberOr(c, "density", w);
                                          rdf.method = stringOr(c, "method");
                                          s.contactRdf = std::move(rdf);
                                        }};
  return entry;
}

// {"theta_deg", "all", "strong", "fcut", "bin_width_deg", "all_count", "strong_count"}
const StatisticJsonEntry& contactAnglesJson() {
  static const StatisticJsonEntry entry{
      "contact_angles",
      [](const Statistics& s, json::object& block) {
        if (!s.contactAngles) return;
        const ContactAngles& a = *s.contactAngles;
        block["contact_angles"] =
            json::object{{"theta_deg", numbers(a.thetaDeg)},
                         {"all", numbers(a.all)},
                         {"strong", numbers(a.strong)},
                         {"fcut", number(a.fcut)},
                         {"bin_width_deg", number(a.binWidthDeg)},
                         {"all_count", static_cast<std::uint64_t>(a.allCount)},
                         {"strong_count", static_cast<std::uint64_t>(a.strongCount)}};
      },
      [](const json::object& block, Statistics& s) {
        const json::value* v = block.if_contains("contact_angles");
        if (!v) return;
        const std::string w = "statistics.contact_angles";
        const json::object& c = objectAt(*v, w);
        ContactAngles a;
        a.thetaDeg = numbersAt(c, "theta_deg", w);
        a.all = numbersAt(c, "all", w);
        a.strong = numbersAt(c, "strong", w);
        a.fcut = numberOr(c, "fcut", w, 0.0);
        a.binWidthDeg = numberOr(c, "bin_width_deg", w, 0.0);
        a.allCount = countOr(c, "all_count", w);
        a.strongCount = countOr(c, "strong_count", w);
        s.contactAngles = std::move(a);
      }};
  return entry;
}

// {"fcut", "contacts_above", "force_above", "coordination", "mean_cluster_size",
//  "contacts_below", "force_below", "largest_cluster", "clusters", "particles"}
const StatisticJsonEntry& networksJson() {
  static const StatisticJsonEntry entry{"networks",
                                        [](const Statistics& s, json::object& block) {
                                          if (!s.networks) return;
                                          const ForceNetworks& n = *s.networks;
                                          block["networks"] = json::object{
                                              {"fcut", numbers(n.fcut)},
                                              {"contacts_above", numbers(n.contactsAbove)},
                                              {"force_above", numbers(n.forceAbove)},
                                              {"coordination", numbers(n.coordination)},
                                              {"mean_cluster_size", numbers(n.meanClusterSize)},
                                              {"contacts_below", numbers(n.contactsBelow)},
                                              {"force_below", numbers(n.forceBelow)},
                                              {"largest_cluster", counts(n.largestCluster)},
                                              {"clusters", counts(n.clusters)},
                                              {"particles", counts(n.particles)}};
                                        },
                                        [](const json::object& block, Statistics& s) {
                                          const json::value* v = block.if_contains("networks");
                                          if (!v) return;
                                          const std::string w = "statistics.networks";
                                          const json::object& c = objectAt(*v, w);
                                          ForceNetworks n;
                                          n.fcut = numbersAt(c, "fcut", w);
                                          n.contactsAbove = numbersAt(c, "contacts_above", w);
                                          n.forceAbove = numbersAt(c, "force_above", w);
                                          n.coordination = numbersAt(c, "coordination", w);
                                          n.meanClusterSize = numbersAt(c, "mean_cluster_size", w);
                                          n.contactsBelow = numbersAt(c, "contacts_below", w);
                                          n.forceBelow = numbersAt(c, "force_below", w);
                                          n.largestCluster = countsAt(c, "largest_cluster", w);
                                          n.clusters = countsAt(c, "clusters", w);
                                          n.particles = countsAt(c, "particles", w);
                                          s.networks = std::move(n);
                                        }};
  return entry;
}

// {"z", "phi", "bin_width"}
const StatisticJsonEntry& phiProfileJson() {
  static const StatisticJsonEntry entry{"phi_profile",
                                        [](const Statistics& s, json::object& block) {
                                          if (!s.phiProfile) return;
                                          block["phi_profile"] = json::object{
                                              {"z", numbers(s.phiProfile->z)},
                                              {"phi", numbers(s.phiProfile->phi)},
                                              {"bin_width", number(s.phiProfile->binWidth)}};
                                        },
                                        [](const json::object& block, Statistics& s) {
                                          const json::value* v = block.if_contains("phi_profile");
                                          if (!v) return;
                                          const std::string w = "statistics.phi_profile";
                                          const json::object& c = objectAt(*v, w);
                                          PhiProfile p;
                                          p.z = numbersAt(c, "z", w);
                                          p.phi = numbersAt(c, "phi", w);
                                          p.binWidth = numberOr(c, "bin_width", w, 0.0);
                                          s.phiProfile = std::move(p);
                                        }};
  return entry;
}

// ---- the registry and the whole blocks ------------------------------------------------------

const std::vector<const StatisticJsonEntry*>& statisticJsonEntries() {
  static const std::vector<const StatisticJsonEntry*> entries = {
      GRANULAR_STATISTICS(GRANULAR_STATISTIC_ADDRESS, Json)};
  return entries;
}

json::object statisticsBlockToJson(const Statistics& s) {
  json::object block;
  for (const StatisticJsonEntry* entry : statisticJsonEntries()) entry->write(s, block);
  return block;
}

json::value toJson(const Statistics& stats) {
  return json::object{{"packing", toJson(stats.packing)},
                      {"statistics", statisticsBlockToJson(stats)}};
}

Statistics statisticsFromJson(const json::value& value) {
  const json::object& root = objectAt(value, "results");
  Statistics s;
  if (const json::value* p = root.if_contains("packing"))
    s.packing = packingScalarsFromJson(objectAt(*p, "packing"));
  const json::value* block = root.if_contains("statistics");
  if (!block) return s;
  const json::object& o = objectAt(*block, "statistics");
  for (const StatisticJsonEntry* entry : statisticJsonEntries()) entry->read(o, s);
  return s;
}

json::value toJson(const StatisticsAggregate& aggregate) {
  json::object root;
  root["samples"] = static_cast<std::uint64_t>(aggregate.samples);
  for (const auto& [key, scalar] : aggregate.scalars) {
    const auto [parent, leaf] = splitLast(key);
    nestedObject(root, parent)[leaf] =
        json::object{{"mean", number(scalar.mean)},
                     {"stderr", number(scalar.standardError)},
                     {"n", static_cast<std::uint64_t>(scalar.samples)}};
  }
  for (const auto& [key, curve] : aggregate.curves) {
    const auto [parent, leaf] = splitLast(key);
    json::object& node = nestedObject(root, parent);
    node[curve.xName] = numbers(curve.x);
    node[leaf] = json::object{{"mean", numbers(curve.mean)},
                              {"stderr", numbers(curve.standardError)},
                              {"n", counts(curve.samples)}};
  }
  return root;
}

json::value toJson(const AggregatedField& field) {
  using Kind = AggregatedField::Kind;
  auto error = [](const std::optional<double>& e) {
    return e ? json::value(*e) : json::value(nullptr);
  };
  switch (field.kind) {
    case Kind::Null:
      return nullptr;
    case Kind::Scalar:
      return json::object{{"mean", number(field.mean)},
                          {"stderr", error(field.standardError)},
                          {"n", static_cast<std::uint64_t>(field.samples)}};
    case Kind::Series: {
      json::array errors;
      errors.reserve(field.standardErrors.size());
      for (const auto& e : field.standardErrors) errors.push_back(error(e));
      return json::object{{"mean", numbers(field.means)},
                          {"stderr", std::move(errors)},
                          {"n", static_cast<std::uint64_t>(field.samples)}};
    }
    case Kind::Text:
      return json::value(field.text);
    case Kind::List: {
      json::array items;
      items.reserve(field.items.size());
      for (const AggregatedField& item : field.items) items.push_back(toJson(item));
      return items;
    }
    case Kind::Object: {
      json::object members;
      for (const auto& [key, value] : field.members) members[key] = toJson(value);
      return members;
    }
  }
  return nullptr;
}

json::value toJson(const ParameterSweep& sweep) {
  json::array aggregates;
  for (const StatisticsAggregate& a : sweep.aggregates) aggregates.push_back(toJson(a));
  return json::object{{"parameter", sweep.parameter},
                      {"values", numbers(sweep.values)},
                      {"aggregates", std::move(aggregates)}};
}

}  // namespace granular::schema
