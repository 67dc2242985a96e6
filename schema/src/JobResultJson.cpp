#include "granular/schema/JobResultJson.hpp"

#include <boost/json.hpp>
#include <cmath>
#include <stdexcept>

#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace granular::schema {
namespace json = boost::json;

namespace {

json::array stringArray(const std::vector<std::string>& items) {
  json::array out;
  for (const std::string& s : items) out.emplace_back(s);
  return out;
}

json::object modelToJson(const RunModel& m) {
  return {{"law", contactLawName(m.law)},
          {"friction", m.friction},
          {"tangential_damping", m.tangentialDamping},
          {"rotation", m.rotation},
          {"kernel", m.kernel()},
          {"boundaries", stringArray(m.boundaries)},
          {"mobile", m.mobile},
          {"frozen", m.frozen},
          {"dt", m.dt},
          {"critical_dt", m.criticalTimeStep},
          {"statistics", stringArray(m.statistics)}};
}

json::object runToJson(const RunRecord& r) {
  json::object o{{"steps", r.steps},
                 {"wall_s", r.wallSeconds},
                 {"particle_steps_per_s", r.particleStepsPerSecond},
                 {"threads", r.threads},
                 {"engine_version", r.engineVersion},
                 {"engine", engineKindName(r.engine)}};
  if (r.engine == EngineKind::Lammps) {
    o["mpi_ranks"] = r.lammps.mpiRanks;
    o["lammps_version"] = r.lammps.lammpsVersion;
    o["command"] = r.lammps.command;
  } else {
    o["neighbour_builds"] = r.neighbourBuilds;
    o["fused_steps"] = r.fusedSteps;
  }
  o["model"] = modelToJson(r.model);
  o["peak_memory_bytes"] =
      r.peakMemoryBytes ? json::value(*r.peakMemoryBytes) : json::value(nullptr);
  // JSON has no NaN: an unknown figure is null
  o["bytes_per_particle"] =
      std::isfinite(r.bytesPerParticle) ? json::value(r.bytesPerParticle) : json::value(nullptr);
  return o;
}

json::object packingToJson(const PackingOutcome& p) {
  json::object o = toJson(p.scalars);
  o["settled"] = p.settle.settled;
  o["settle_criterion"] = p.settle.criterion;
  o["time"] = p.settle.time;
  o["frozen"] = p.settle.frozen;
  o["mean_overlap"] = p.scalars.meanOverlap;
  o["max_overlap"] = p.scalars.maxOverlap;
  return o;
}

json::object errorToJson(const JobError& e) {
  json::object o{{"code", e.code}, {"message", e.message}};
  if (e.step) o["step"] = *e.step;
  if (e.particle) o["particle"] = *e.particle;
  return o;
}

[[noreturn]] void bad(const std::string& field, const char* want) {
  throw std::runtime_error("result.json: " + field + " must be " + want);
}

const json::value& member(const json::object& o, const char* key, const std::string& path) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr) throw std::runtime_error("result.json has no " + path + key);
  return *v;
}

const json::object& objectAt(const json::object& o, const char* key, const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_object()) bad(path + key, "an object");
  return v.get_object();
}

double numberAt(const json::object& o, const char* key, const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_number()) bad(path + key, "a number");
  return v.to_number<double>();
}

std::int64_t integerAt(const json::object& o, const char* key, const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_int64() && !v.is_uint64()) bad(path + key, "an integer");
  return v.to_number<std::int64_t>();
}

bool boolAt(const json::object& o, const char* key, const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_bool()) bad(path + key, "true or false");
  return v.get_bool();
}

std::string stringAt(const json::object& o, const char* key, const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_string()) bad(path + key, "a string");
  return std::string(v.get_string());
}

std::vector<std::string> stringsAt(const json::object& o, const char* key,
                                   const std::string& path) {
  const json::value& v = member(o, key, path);
  if (!v.is_array()) bad(path + key, "an array of strings");
  std::vector<std::string> out;
  for (const json::value& e : v.get_array()) {
    if (!e.is_string()) bad(path + key, "an array of strings");
    out.emplace_back(e.get_string());
  }
  return out;
}

RunModel modelFromJson(const json::object& o) {
  const std::string at = "run.model.";
  RunModel m;
  if (!parseContactLaw(stringAt(o, "law", at), m.law)) bad(at + "law", "hooke or hertz");
  m.friction = boolAt(o, "friction", at);
  m.tangentialDamping = boolAt(o, "tangential_damping", at);
  m.rotation = boolAt(o, "rotation", at);
  m.boundaries = stringsAt(o, "boundaries", at);
  m.mobile = integerAt(o, "mobile", at);
  m.frozen = integerAt(o, "frozen", at);
  m.dt = numberAt(o, "dt", at);
  m.criticalTimeStep = numberAt(o, "critical_dt", at);
  m.statistics = stringsAt(o, "statistics", at);
  return m;
}

RunRecord runFromJson(const json::object& o) {
  const std::string at = "run.";
  RunRecord r;
  r.steps = integerAt(o, "steps", at);
  r.wallSeconds = numberAt(o, "wall_s", at);
  r.particleStepsPerSecond = numberAt(o, "particle_steps_per_s", at);
  r.threads = static_cast<int>(integerAt(o, "threads", at));
  r.engineVersion = stringAt(o, "engine_version", at);
  if (!parseEngineKind(stringAt(o, "engine", at), r.engine))
    bad(at + "engine", "granular or lammps");
  if (r.engine == EngineKind::Lammps) {
    r.lammps.mpiRanks = static_cast<int>(integerAt(o, "mpi_ranks", at));
    r.lammps.lammpsVersion = stringAt(o, "lammps_version", at);
    r.lammps.command = stringAt(o, "command", at);
  } else {
    r.neighbourBuilds = integerAt(o, "neighbour_builds", at);
    r.fusedSteps = integerAt(o, "fused_steps", at);
  }
  r.model = modelFromJson(objectAt(o, "model", at));
  // absent from the results of older workers
  if (const json::value* m = o.if_contains("peak_memory_bytes"); m && !m->is_null())
    r.peakMemoryBytes = integerAt(o, "peak_memory_bytes", at);
  if (const json::value* b = o.if_contains("bytes_per_particle"); b && b->is_number())
    r.bytesPerParticle = b->to_number<double>();
  return r;
}

PackingOutcome packingFromJson(const json::object& o, const PackingScalars& scalars) {
  const std::string at = "packing.";
  PackingOutcome p;
  p.scalars = scalars;
  p.settle.settled = boolAt(o, "settled", at);
  p.settle.criterion = stringAt(o, "settle_criterion", at);
  p.settle.time = numberAt(o, "time", at);
  p.settle.frozen = integerAt(o, "frozen", at);
  p.scalars.meanOverlap = numberAt(o, "mean_overlap", at);
  p.scalars.maxOverlap = numberAt(o, "max_overlap", at);
  return p;
}

JobError errorFromJson(const json::object& root, const std::string& state) {
  JobError e;
  const json::value* v = root.if_contains("error");
  if (v == nullptr) {
    e.code = "run_failed";
    e.message = "the worker reported state " + state;
    return e;
  }
  if (!v->is_object()) bad("error", "an object");
  const json::object& o = v->get_object();
  e.code = stringAt(o, "code", "error.");
  e.message = stringAt(o, "message", "error.");
  if (o.contains("step")) e.step = integerAt(o, "step", "error.");
  if (o.contains("particle")) e.particle = integerAt(o, "particle", "error.");
  return e;
}

}  // namespace

json::object toJson(const JobResult& result) {
  json::object o{{"state", result.succeeded ? "succeeded" : "failed"},
                 {"params", toJson(result.params)}};
  if (!result.succeeded) {
    o["error"] = errorToJson(result.error);
    return o;
  }
  o["warnings"] = stringArray(result.warnings);
  o["packing"] = packingToJson(result.packing);
  o["run"] = runToJson(result.run);
  o["statistics"] = statisticsBlockToJson(result.statistics);
  return o;
}

std::string jobResultText(const JobResult& result) { return json::serialize(toJson(result)); }

JobResult jobResultFromJson(const json::value& value) {
  if (!value.is_object()) throw std::runtime_error("result.json is not a JSON object");
  const json::object& root = value.get_object();
  const json::value* state = root.if_contains("state");
  if (state == nullptr || !state->is_string()) throw std::runtime_error("result.json has no state");
  JobResult r;
  r.succeeded = state->get_string() == "succeeded";
  if (!r.succeeded) {
    if (const json::value* params = root.if_contains("params")) r.params = jobSpecFromJson(*params);
    r.error = errorFromJson(root, std::string(state->get_string()));
    return r;
  }
  r.params = jobSpecFromJson(member(root, "params", ""));
  if (root.contains("warnings")) r.warnings = stringsAt(root, "warnings", "");
  try {
    r.statistics = statisticsFromJson(value);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("result.json: ") + e.what());
  }
  r.packing = packingFromJson(objectAt(root, "packing", ""), r.statistics.packing);
  r.run = runFromJson(objectAt(root, "run", ""));
  return r;
}

}  // namespace granular::schema
