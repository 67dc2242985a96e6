#include "granular/schema/JobSpecJson.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <climits>
#include <cmath>
#include <functional>
#include <map>

#include "granular/schema/CanonicalJson.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::schema {
namespace json = boost::json;

namespace {

const char* kindName(json::kind k) {
  switch (k) {
    case json::kind::null:
      return "null";
    case json::kind::bool_:
      return "a boolean";
    case json::kind::int64:
    case json::kind::uint64:
    case json::kind::double_:
      return "a number";
    case json::kind::string:
      return "a string";
    case json::kind::array:
      return "an array";
    case json::kind::object:
      return "an object";
  }
  return "?";
}

[[noreturn]] void wrongType(const std::string& field, const json::value& v, const char* want) {
  throw ConfigError(field, field + " must be " + want + ", got " + kindName(v.kind()));
}

double toDouble(const std::string& field, const json::value& v) {
  double d = 0.0;
  if (v.is_double()) {
    d = v.get_double();
  } else if (v.is_int64()) {
    d = static_cast<double>(v.get_int64());
  } else if (v.is_uint64()) {
    d = static_cast<double>(v.get_uint64());
  } else {
    wrongType(field, v, "a number");
  }
  if (!std::isfinite(d)) throw ConfigError(field, field + " must be a finite number");
  return d;
}

std::int64_t toInteger(const std::string& field, const json::value& v) {
  if (v.is_int64()) return v.get_int64();
  if (v.is_uint64()) {
    if (v.get_uint64() > static_cast<std::uint64_t>(INT64_MAX)) {
      throw ConfigError(field, field + " is too large");
    }
    return static_cast<std::int64_t>(v.get_uint64());
  }
  const double d = toDouble(field, v);
  if (d != std::floor(d) || std::fabs(d) > 9.0e15) {
    throw ConfigError(field, field + " = " + formatNumber(d) + " must be an integer");
  }
  return static_cast<std::int64_t>(d);
}

std::string toString(const std::string& field, const json::value& v) {
  if (!v.is_string()) wrongType(field, v, "a string");
  return std::string(v.get_string());
}

using FieldSetter = std::function<void(JobSpec&, const std::string&, const json::value&)>;

void parseSettle(SettleSpec& s, const json::value& v) {
  if (!v.is_object()) wrongType("settle", v, "an object");
  for (const auto& [key, val] : v.get_object()) {
    const std::string field = "settle." + std::string(key);
    if (key == "ke_ratio") {
      s.keRatio = toDouble(field, val);
    } else if (key == "hold_steps") {
      s.holdSteps = toInteger(field, val);
    } else if (key == "window_steps") {
      s.windowSteps = toInteger(field, val);
    } else if (key == "max_displacement") {
      s.maxDisplacement = toDouble(field, val);
    } else if (key == "structural_ke_ratio") {
      s.structuralKeRatio = toDouble(field, val);
    } else if (key == "max_time") {
      s.maxTime = toDouble(field, val);
    } else if (key == "pe_ratio") {
      s.peRatio = toDouble(field, val);
    } else if (key == "pe_hold_steps") {
      s.peHoldSteps = toInteger(field, val);
    } else {
      throw ConfigError(field, "unknown field " + field);
    }
  }
}

const std::map<std::string, FieldSetter>& setters() {
  static const std::map<std::string, FieldSetter> table = {
      {"scene",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         if (!parseSceneKind(toString(f, v), s.scene)) {
           throw ConfigError(f, "scene must be periodic-flat, periodic-rough or cylinder");
         }
       }},
      {"n", [](JobSpec& s, const std::string& f, const json::value& v) { s.n = toInteger(f, v); }},
      {"box",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         if (!v.is_array() || v.get_array().size() != 2) wrongType(f, v, "an array [Lx, Ly]");
         s.box = {toDouble(f, v.get_array()[0]), toDouble(f, v.get_array()[1])};
       }},
      {"diameter",
       [](JobSpec& s, const std::string& f, const json::value& v) { s.diameter = toDouble(f, v); }},
      {"law",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         if (!parseContactLaw(toString(f, v), s.law)) {
           throw ConfigError(f, "law must be hooke or hertz");
         }
       }},
      {"mu", [](JobSpec& s, const std::string& f, const json::value& v) { s.mu = toDouble(f, v); }},
      {"kn", [](JobSpec& s, const std::string& f, const json::value& v) { s.kn = toDouble(f, v); }},
      {"kt",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         s.kt = toDouble(f, v);
         if (s.kt < 0.0) throw ConfigError(f, "kt = " + formatNumber(s.kt) + " must be >= 0");
       }},
      {"gamma_n",
       [](JobSpec& s, const std::string& f, const json::value& v) { s.gammaN = toDouble(f, v); }},
      {"gamma_t",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         s.gammaT = toDouble(f, v);
         if (s.gammaT < 0.0) {
           throw ConfigError(f, "gamma_t = " + formatNumber(s.gammaT) + " must be >= 0");
         }
       }},
      {"dt", [](JobSpec& s, const std::string& f, const json::value& v) { s.dt = toDouble(f, v); }},
      {"seed",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         const std::int64_t seed = toInteger(f, v);
         if (seed < 0) throw ConfigError(f, "seed = " + std::to_string(seed) + " must be >= 0");
         s.seed = static_cast<std::uint64_t>(seed);
       }},
      {"threads",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         // the range is JobSpec::validate's; a count beyond int saturates into its message
         const std::int64_t t = toInteger(f, v);
         s.threads = static_cast<int>(std::clamp<std::int64_t>(t, INT_MIN, INT_MAX));
       }},
      {"fill",
       [](JobSpec& s, const std::string& f, const json::value& v) { s.fill = toDouble(f, v); }},
      {"engine",
       [](JobSpec& s, const std::string& f, const json::value& v) {
         if (!parseEngineKind(toString(f, v), s.engine)) {
           throw ConfigError(f, "engine must be granular or lammps");
         }
       }},
      {"settle",
       [](JobSpec& s, const std::string&, const json::value& v) { parseSettle(s.settle, v); }},
  };
  return table;
}

}  // namespace

JobSpec jobSpecFromJson(const json::value& value) {
  if (!value.is_object()) throw ConfigError("", "a job spec must be a JSON object");
  JobSpec spec;
  const auto& table = setters();
  for (const auto& [key, val] : value.get_object()) {
    const std::string field(key);
    const auto it = table.find(field);
    if (it == table.end()) throw ConfigError(field, "unknown field " + field);
    it->second(spec, field, val);
  }
  JobSpec r = spec.resolved();
  r.validate();
  return r;
}

JobSpec jobSpecFromJsonText(const std::string& text) {
  boost::system::error_code ec;
  json::parse_options opts;
  opts.max_depth = 16;
  json::value v = json::parse(text, ec, {}, opts);
  if (ec) throw ConfigError("", "the spec is not valid JSON");
  return jobSpecFromJson(v);
}

std::string canonicalJson(const JobSpec& s) {
  json::object o;
  if (s.scene != SceneKind::Cylinder) {
    o["box"] = json::array{s.box[0], s.box[1]};
  } else {
    o["diameter"] = s.diameter;
  }
  o["dt"] = s.dt;
  // the default engine is left out, so that jobs stored before the field existed keep their
  // identity; any other engine is part of it
  if (s.engine != EngineKind::Granular) o["engine"] = engineKindName(s.engine);
  o["fill"] = s.fill;
  o["gamma_n"] = s.gammaN;
  o["gamma_t"] = s.gammaT;
  o["kn"] = s.kn;
  o["kt"] = s.kt;
  o["law"] = contactLawName(s.law);
  o["mu"] = s.mu;
  o["n"] = s.n;
  o["scene"] = sceneKindName(s.scene);
  o["seed"] = s.seed;
  json::object settle{{"hold_steps", s.settle.holdSteps},
                      {"ke_ratio", s.settle.keRatio},
                      {"max_displacement", s.settle.maxDisplacement},
                      {"max_time", s.settle.maxTime},
                      {"structural_ke_ratio", s.settle.structuralKeRatio},
                      {"window_steps", s.settle.windowSteps}};
  // the energy criterion's fields came later: written where they differ from the defaults, so
  // that the text (and the identity) of a spec that does not name them stays what it was; the
  // engine version in the job identity tells the criteria of one release from another's
  const SettleSpec defaults;
  if (s.settle.peRatio != defaults.peRatio) settle["pe_ratio"] = s.settle.peRatio;
  if (s.settle.peHoldSteps != defaults.peHoldSteps) settle["pe_hold_steps"] = s.settle.peHoldSteps;
  o["settle"] = std::move(settle);
  o["threads"] = static_cast<std::int64_t>(s.threads);
  return canonicalText(o);
}

json::value toJson(const JobSpec& resolved) { return json::parse(canonicalJson(resolved)); }

}  // namespace granular::schema
