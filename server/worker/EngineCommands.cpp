#include "EngineCommands.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "JobFiles.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/engine/Probe.hpp"
#include "granular/engine/SceneSpec.hpp"
#include "granular/lammps/LammpsModel.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;

namespace {

/// The largest request or spec file read [bytes].
constexpr std::uintmax_t kMaxInputBytes = 64u << 20;

json::value readJsonFile(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw schema::ConfigError("", "cannot read " + path + ": " + ec.message());
  if (size > kMaxInputBytes) throw schema::ConfigError("", path + " is larger than 64 MiB");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  boost::system::error_code parseError;
  json::value v = json::parse(text.str(), parseError);
  if (parseError || !v.is_object()) throw schema::ConfigError("", path + " is not a JSON object");
  return v;
}

const json::value& member(const json::object& o, const char* key, const std::string& where) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr) throw schema::ConfigError(where + key, where + key + " is missing");
  return *v;
}

std::string stringMember(const json::object& o, const char* key, const std::string& where) {
  const json::value& v = member(o, key, where);
  if (!v.is_string()) throw schema::ConfigError(where + key, where + key + " must be a string");
  return std::string(v.get_string());
}

bool boolMember(const json::object& o, const char* key) {
  const json::value* v = o.if_contains(key);
  return v != nullptr && v->is_bool() && v->get_bool();
}

double exactMember(const json::object& o, const char* key, const std::string& where) {
  try {
    return schema::exactNumberFrom(member(o, key, where), where + key);
  } catch (const std::invalid_argument& e) {
    throw schema::ConfigError(where + key, e.what());
  }
}

/// The engine's verdict on one job spec: null, or {"field", "message"} of its ConfigError.
json::value checkJob(const json::object& entry) {
  try {
    const schema::JobSpec job =
        schema::jobSpecFromJsonText(stringMember(entry, "params", "jobs[]."));
    engine::SceneSpec scene = engine::sceneSpecFromJob(job);
    scene.allowUnstableTimeStep = boolMember(entry, "allow_unstable_dt");
    engine::validateScene(scene);
    if (boolMember(entry, "lammps") && job.engine == schema::EngineKind::Lammps) {
      lammps::checkLammpsCanModel(scene);
    }
    return nullptr;
  } catch (const schema::ConfigError& e) {
    return json::object{{"field", e.field()}, {"message", e.what()}};
  }
}

json::object collisionTimes(const json::object& request) {
  const std::string where = "collision_times.";
  engine::SceneSpec model;
  const std::string law = stringMember(request, "law", where);
  if (!schema::parseContactLaw(law, model.law)) {
    throw schema::ConfigError(where + "law", where + "law = \"" + law + "\" is not a contact law");
  }
  model.kn = exactMember(request, "kn", where);
  model.kt = exactMember(request, "kt", where);
  model.gammaN = exactMember(request, "gamma_n", where);
  json::array soft;
  if (const json::value* factors = request.if_contains("kn_factors");
      factors && factors->is_array()) {
    for (const json::value& f : factors->get_array()) {
      const double factor = schema::exactNumberFrom(f, where + "kn_factors[]");
      engine::SceneSpec s = model;
      s.kn *= factor;
      s.gammaN *= std::sqrt(factor);
      soft.push_back(schema::exactNumber(engine::collisionTime(s)));
    }
  }
  return json::object{{"base", schema::exactNumber(engine::collisionTime(model))}, {"kn", soft}};
}

}  // namespace

int runCheckCommand(const std::string& requestPath) {
  try {
    const json::value request = readJsonFile(requestPath);
    const json::object& o = request.get_object();
    json::object answer;
    json::array verdicts;
    if (const json::value* jobs = o.if_contains("jobs"); jobs && jobs->is_array()) {
      for (const json::value& entry : jobs->get_array()) {
        if (!entry.is_object()) throw schema::ConfigError("jobs", "jobs[] must be objects");
        verdicts.push_back(checkJob(entry.get_object()));
      }
    }
    const bool allAccepted = std::all_of(verdicts.begin(), verdicts.end(),
                                         [](const json::value& v) { return v.is_null(); });
    answer["jobs"] = std::move(verdicts);
    const json::value* c = o.if_contains("collision_times");
    if (allAccepted && c != nullptr && c->is_object()) {
      answer["collision_times"] = collisionTimes(c->get_object());
    }
    std::cout << json::serialize(answer) << '\n' << std::flush;
    return 0;
  } catch (const schema::ConfigError& e) {
    std::cerr << "granular-worker check: " << e.what() << '\n';
    return kWorkerExitBadSpec;
  } catch (const std::exception& e) {
    std::cerr << "granular-worker check: " << e.what() << '\n';
    return kWorkerExitFailed;
  }
}

namespace {

void emit(const json::object& event) { std::cout << json::serialize(event) << '\n' << std::flush; }

/// The restitution of each setting, as the speed-accuracy aggregate reads it.
json::object restitutionBlock(const json::array& jobs, double speed) {
  json::object out;
  for (const json::value& entry : jobs) {
    if (!entry.is_object()) throw schema::ConfigError("jobs", "jobs[] must be objects");
    const json::object& e = entry.get_object();
    const std::string id = stringMember(e, "id", "jobs[].");
    double restitution = std::numeric_limits<double>::quiet_NaN();
    json::array phases;
    try {
      const engine::SceneSpec scene = engine::sceneSpecFromJob(
          schema::jobSpecFromJsonText(stringMember(e, "params", "jobs[].")));
      const engine::RestitutionProbe p = engine::restitution(scene, speed);
      restitution = p.restitution;
      if (std::isfinite(p.restitution)) {
        for (double v : p.values) phases.push_back(schema::exactNumber(v));
      }
    } catch (const std::exception&) {
      // refused by the engine: no restitution
    }
    out[id] = json::object{{"restitution", schema::exactNumber(restitution)}, {"phases", phases}};
  }
  return json::object{{"speed", schema::exactNumber(speed)}, {"jobs", out}};
}

}  // namespace

int runProbeCommand(const std::string& specPath, const std::string& outDir) {
  const auto start = std::chrono::steady_clock::now();
  json::value spec;
  double speed = 1.0;
  engine::StabilityMapOptions options;
  const json::array* jobs = nullptr;
  try {
    spec = readJsonFile(specPath);
    const json::object& o = spec.get_object();
    if (stringMember(o, "probe", "") != "speed-accuracy") {
      throw schema::ConfigError("probe", "probe must be \"speed-accuracy\"");
    }
    speed = exactMember(o, "restitution_speed", "");
    if (o.contains("stability_kn")) options.kn = exactMember(o, "stability_kn", "");
    const json::value& list = member(o, "jobs", "");
    if (!list.is_array()) throw schema::ConfigError("jobs", "jobs must be an array");
    jobs = &list.get_array();
  } catch (const schema::ConfigError& e) {
    std::cerr << "granular-worker probe: " << e.what() << '\n';
    return kWorkerExitBadSpec;
  }
  emit({{"event", "started"}, {"step", 0}, {"steps_max", 0}, {"probe", "speed-accuracy"}});
  try {
    fs::create_directories(fs::path(outDir) / "plots");
    json::object restitution = restitutionBlock(*jobs, speed);
    const schema::StabilityMap map = engine::stabilityMap(options);
    writeFileAtomically((fs::path(outDir) / "plots" / "stability.svg").string(),
                        analysis::renderStabilityMap(map));
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    json::object result{
        {"state", "succeeded"},
        {"params", spec},
        {"packing", json::object{}},
        {"run", json::object{{"probe", "speed-accuracy"},
                             {"wall_s", wall},
                             {"settings", jobs->size()},
                             {"engine_version", GRANULAR_ENGINE_VERSION}}},
        {"statistics", json::object{{"restitution", std::move(restitution)},
                                    {"stability_map", schema::stabilityMapToJson(
                                                          map, schema::NumberSpelling::Exact)}}}};
    writeFileAtomically((fs::path(outDir) / "result.json").string(), json::serialize(result));
    emit({{"event", "done"}, {"state", "succeeded"}});
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "granular-worker probe: " << e.what() << '\n';
    const json::object result{
        {"state", "failed"},
        {"params", spec},
        {"error", json::object{{"code", "probe_failed"}, {"message", e.what()}}}};
    writeFileAtomically((fs::path(outDir) / "result.json").string(), json::serialize(result));
    emit({{"event", "done"}, {"state", "failed"}});
    return kWorkerExitFailed;
  }
}

}  // namespace granular::server
