#include "StudyPlanner.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cctype>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "Sha256.hpp"
#include "executors/SlurmExecutor.hpp"
#include "granular/schema/CanonicalJson.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpecJson.hpp"

#include "EngineChecks.hpp"
#include "SpeedAccuracy.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"

namespace granular::server {

namespace json = boost::json;
using schema::ConfigError;

namespace {

/// The engine's checks: the configured stand-in, else `granular-worker check`.
EngineCheckAnswer askEngineOf(const PlannerConfig& config, const std::vector<EngineJobCheck>& jobs,
                              const std::optional<CollisionTimeRequest>& collisionTimes) {
  if (config.engineChecks) return config.engineChecks(jobs, collisionTimes);
  return askEngine(config.worker, jobs, collisionTimes);
}

const json::object& requireObject(const json::value& v, const std::string& field) {
  if (!v.is_object()) throw ConfigError(field, field + " must be an object");
  return v.get_object();
}

/// The top-level key of a dotted field path.
std::string topKey(const std::string& field) { return field.substr(0, field.find('.')); }

/// A number array of a speed_accuracy key, each value checked by `ok`.
std::vector<double> numberList(const json::object& block, const char* key,
                               std::vector<double> fallback, bool (*ok)(double), const char* rule) {
  const json::value* v = block.if_contains(key);
  const std::string field = std::string("speed_accuracy.") + key;
  if (v == nullptr) return fallback;
  if (!v->is_array() || v->get_array().empty()) {
    throw ConfigError(field, field + " must be a non-empty array of numbers");
  }
  std::vector<double> out;
  for (const auto& e : v->get_array()) {
    if (!e.is_number() || !ok(e.to_number<double>())) {
      throw ConfigError(field, field + ": every value must be " + rule);
    }
    out.push_back(e.to_number<double>());
  }
  std::sort(out.begin(), out.end());
  if (std::adjacent_find(out.begin(), out.end()) != out.end()) {
    throw ConfigError(field, field + " holds a value twice");
  }
  return out;
}

}  // namespace

std::string jobHash(const std::string& canonicalParams, const std::string& engineVersion,
                    const std::string& canonicalAnalysis) {
  return sha256Hex("granular-job\n" + canonicalParams + "\n" + engineVersion + "\n" +
                   canonicalAnalysis);
}

std::string executorRequestFromJson(const json::value& value,
                                    const std::vector<std::string>& available) {
  const std::vector<std::string> names =
      available.empty() ? std::vector<std::string>{"local"} : available;
  auto checkKind = [&](const std::string& kind, const std::string& field) {
    if (kind != "local" && kind != "slurm") {
      throw ConfigError(field, field + " = \"" + kind + "\" must be \"local\" or \"slurm\"");
    }
    if (std::find(names.begin(), names.end(), kind) == names.end()) {
      throw ConfigError(field, field + " = \"" + kind + "\": this daemon has no " + kind +
                                   " executor (see granulard --slurm-* options)");
    }
  };
  json::object request;
  if (value.is_string()) {
    const std::string kind(value.get_string());
    checkKind(kind, "executor");
    request["kind"] = kind;
    return schema::canonicalText(request);
  }
  if (!value.is_object()) {
    throw ConfigError("executor", "executor must be \"local\", \"slurm\" or an object");
  }
  const json::object& o = value.get_object();
  const json::value* kindValue = o.if_contains("kind");
  if (kindValue == nullptr || !kindValue->is_string()) {
    throw ConfigError("executor.kind", "executor.kind must be \"local\" or \"slurm\"");
  }
  const std::string kind(kindValue->get_string());
  checkKind(kind, "executor.kind");
  request["kind"] = kind;
  for (const auto& [keyView, v] : o) {
    const std::string key(keyView);
    const std::string field = "executor." + key;
    if (key == "kind") continue;
    if (key != "partition" && key != "time_limit" && key != "cpus_per_job") {
      throw ConfigError(field, "unknown field " + field);
    }
    if (kind != "slurm") throw ConfigError(field, field + " applies to kind \"slurm\" only");
    if (key == "partition") {
      if (!v.is_string() || !isValidSlurmPartition(std::string(v.get_string()))) {
        throw ConfigError(field, field +
                                     " must be a Slurm partition name (letters, digits, "
                                     "'_', '-', '.'; several separated by commas)");
      }
      request[key] = v;
    } else if (key == "time_limit") {
      std::string text;
      if (v.is_int64() && v.get_int64() > 0) {
        text = std::to_string(v.get_int64());  // minutes, as sbatch --time reads a number
      } else if (v.is_string()) {
        text = std::string(v.get_string());
      }
      if (text.empty() || !isValidSlurmTimeLimit(text)) {
        throw ConfigError(field, field +
                                     " must be minutes (a positive integer) or a Slurm time "
                                     "(\"MM:SS\", \"HH:MM:SS\", \"D-HH\", \"D-HH:MM:SS\")");
      }
      request[key] = text;
    } else {
      if (!v.is_int64() || v.get_int64() < 1 || v.get_int64() > ExecutorLimits::kMaxCpusPerJob) {
        throw ConfigError(field, field + " must be an integer from 1 to " +
                                     std::to_string(ExecutorLimits::kMaxCpusPerJob));
      }
      request[key] = v;
    }
  }
  return schema::canonicalText(request);
}

SpeedAccuracyOptions speedAccuracyOptionsFromJson(const json::value* value) {
  SpeedAccuracyOptions o;
  if (value == nullptr) return o;
  const json::object& block = value->get_object();
  for (const auto& [key, v] : block) {
    if (key != "steps_per_collision" && key != "kn_factors" &&
        key != "reference_steps_per_collision" && key != "seed_run") {
      throw ConfigError("speed_accuracy." + std::string(key),
                        "unknown field speed_accuracy." + std::string(key));
    }
  }
  o.stepsPerCollision = numberList(
      block, "steps_per_collision", o.stepsPerCollision,
      [](double x) { return x >= 0.5 && x <= 10000.0; }, "in [0.5, 10000]");
  o.knFactors = numberList(
      block, "kn_factors", o.knFactors, [](double x) { return x >= 1e-3 && x < 1.0; },
      "in [0.001, 1)");
  if (const json::value* r = block.if_contains("reference_steps_per_collision")) {
    if (!r->is_number() || !(r->to_number<double>() > 0.0) || r->to_number<double>() > 20000.0) {
      throw ConfigError("speed_accuracy.reference_steps_per_collision",
                        "speed_accuracy.reference_steps_per_collision must be in (0, 20000]");
    }
    o.referenceStepsPerCollision = r->to_number<double>();
  }
  if (const json::value* r = block.if_contains("seed_run")) {
    if (!r->is_bool())
      throw ConfigError("speed_accuracy.seed_run", "speed_accuracy.seed_run must be true or false");
    o.seedRun = r->get_bool();
  }
  if (!(o.referenceStepsPerCollision > o.stepsPerCollision.back())) {
    throw ConfigError("speed_accuracy.reference_steps_per_collision",
                      "speed_accuracy.reference_steps_per_collision = " +
                          schema::formatNumber(o.referenceStepsPerCollision) +
                          " must be finer than every steps_per_collision (> " +
                          schema::formatNumber(o.stepsPerCollision.back()) + ")");
  }
  return o;
}

namespace {

/// The fields of one job: base with dt (and for the softened series kn, gamma_n and the
/// explicit kt / gamma_t) replaced, and the step-counted settle windows scaled so that they
/// span the same time as at the base dt.
json::object settingFields(const json::object& base, const schema::JobSpec& resolvedBase, double dt,
                           double knFactor) {
  json::object fields = base;
  fields["dt"] = dt;
  if (knFactor != 1.0) {
    const double root = std::sqrt(knFactor);
    fields["kn"] = resolvedBase.kn * knFactor;
    fields["gamma_n"] = resolvedBase.gammaN * root;  // the same restitution
    if (base.contains("kt")) fields["kt"] = resolvedBase.kt * knFactor;
    if (base.contains("gamma_t")) fields["gamma_t"] = resolvedBase.gammaT * root;
  }
  json::object settle = base.contains("settle") && base.at("settle").is_object()
                            ? base.at("settle").get_object()
                            : json::object{};
  const double scale = resolvedBase.dt / dt;
  settle["hold_steps"] = std::max<std::int64_t>(
      1, std::llround(static_cast<double>(resolvedBase.settle.holdSteps) * scale));
  settle["window_steps"] = std::max<std::int64_t>(
      100, std::llround(static_cast<double>(resolvedBase.settle.windowSteps) * scale));
  if (scale != 1.0) {
    settle["pe_hold_steps"] = std::max<std::int64_t>(
        1, std::llround(static_cast<double>(resolvedBase.settle.peHoldSteps) * scale));
  }
  fields["settle"] = settle;
  return fields;
}

}  // namespace

namespace {

/// One job of a speed-accuracy study: its fields and what its sweep entry records.
struct SpeedAccuracySetting {
  json::object fields;
  json::object swept;
};

/// The reference, the dt series (finest first), the seed run and the k_n-softened series, from
/// the engine's collision times of the base model (`engine`: the base and each softened k_n).
std::vector<SpeedAccuracySetting> speedAccuracySettings(const json::object& base,
                                                        const schema::JobSpec& baseJob,
                                                        const SpeedAccuracyOptions& o,
                                                        const EngineCheckAnswer& engine) {
  if (!engine.collisionTime) throw std::runtime_error("the engine gave no collision time");
  const double tCol = *engine.collisionTime;
  const double baseStepsPerCollision = tCol / baseJob.dt;

  std::vector<SpeedAccuracySetting> settings;
  settings.push_back(
      {settingFields(base, baseJob, tCol / o.referenceStepsPerCollision, 1.0),
       {{"series", "reference"}, {"steps_per_collision", o.referenceStepsPerCollision}}});
  for (auto it = o.stepsPerCollision.rbegin(); it != o.stepsPerCollision.rend(); ++it) {
    settings.push_back({settingFields(base, baseJob, tCol / *it, 1.0),
                        {{"series", "dt"}, {"steps_per_collision", *it}}});
  }
  if (o.seedRun) {
    // the chaos of the pour: the dt-series setting nearest the base's, with the next seed
    const double near = *std::min_element(o.stepsPerCollision.begin(), o.stepsPerCollision.end(),
                                          [&](double a, double b) {
                                            return std::abs(std::log(a / baseStepsPerCollision)) <
                                                   std::abs(std::log(b / baseStepsPerCollision));
                                          });
    json::object fields = settingFields(base, baseJob, tCol / near, 1.0);
    fields["seed"] = baseJob.seed + 1;
    settings.push_back({fields, {{"series", "seed"}, {"steps_per_collision", near}}});
  }
  for (auto it = o.knFactors.rbegin(); it != o.knFactors.rend(); ++it) {
    const std::size_t k = static_cast<std::size_t>(it - o.knFactors.rbegin());
    const double dt = engine.softenedCollisionTimes.at(k) / baseStepsPerCollision;
    settings.push_back(
        {settingFields(base, baseJob, dt, *it),
         {{"series", "kn"}, {"kn_factor", *it}, {"steps_per_collision", baseStepsPerCollision}}});
  }

  return settings;
}

/// The probe job of a speed-accuracy study's settings: what `granular-worker probe` reads. The
/// settings' params go as their stored text, so that the probe reads the numbers each job reads.
schema::NewJob probeJob(const std::vector<schema::NewJob>& settings, const json::object& base,
                        const PlannerConfig& config) {
  json::array jobs;
  for (const schema::NewJob& job : settings) {
    jobs.push_back(json::object{{"id", job.id}, {"params", job.params}});
  }
  json::object probe{{"probe", kStudyKindSpeedAccuracy},
                     {"restitution_speed", schema::exactNumber(kRestitutionProbeSpeed)},
                     {"threads", 1},
                     {"jobs", std::move(jobs)}};
  // the map is drawn for the k_n the study's spec gives (the default when it gives none)
  if (const json::value* kn = base.if_contains("kn")) probe["stability_kn"] = *kn;
  schema::NewJob record;
  record.params = schema::canonicalText(probe);
  record.analysis = "{}";
  record.engineVersion = config.engineVersion;
  record.seed = 0;
  record.hash = jobHash(record.params, config.engineVersion, record.analysis);
  record.id = record.hash.substr(0, kIdLength);
  record.sweep = schema::canonicalText(json::object{{"series", kProbeSeries}});
  return record;
}

}  // namespace

StudyPlan planSpeedAccuracy(const std::string& name, const json::object& base,
                            const json::object& analysis, const json::value* options,
                            const json::value& spec, const PlannerConfig& config) {
  const SpeedAccuracyOptions o = speedAccuracyOptionsFromJson(options);
  const auto rethrowUnderBase = [](const ConfigError& e) {
    throw ConfigError(e.field().empty() ? "base" : "base." + e.field(), e.what());
  };
  schema::JobSpec baseJob;
  try {
    baseJob = schema::jobSpecFromJson(base).resolved();
  } catch (const ConfigError& e) {
    rethrowUnderBase(e);
  }
  // the engine: the base as a job would run, and the collision times of its model
  CollisionTimeRequest model;
  model.law = baseJob.law;
  model.kn = baseJob.kn;
  model.kt = baseJob.kt;
  model.gammaN = baseJob.gammaN;
  model.knFactors.assign(o.knFactors.rbegin(), o.knFactors.rend());
  const EngineCheckAnswer baseAnswer =
      askEngineOf(config, {EngineJobCheck{schema::canonicalJson(baseJob), false, false}}, model);
  if (baseAnswer.refusals.at(0)) rethrowUnderBase(*baseAnswer.refusals[0]);
  if (o.stepsPerCollision.size() + o.knFactors.size() + 1 > StudyLimits::kMaxJobs) {
    throw ConfigError("speed_accuracy", "the study expands to more than " +
                                            std::to_string(StudyLimits::kMaxJobs) + " jobs");
  }
  std::vector<SpeedAccuracySetting> settings = speedAccuracySettings(base, baseJob, o, baseAnswer);

  StudyPlan plan;
  const std::string canonicalAnalysis = schema::canonicalText(analysis);
  std::string identity =
      "granular-study\n" + name + "\n" + canonicalAnalysis + "\nspeed-accuracy\n";
  std::vector<EngineJobCheck> checks;
  for (SpeedAccuracySetting& setting : settings) {
    schema::JobSpec job;
    try {
      job = schema::jobSpecFromJson(setting.fields);
    } catch (const ConfigError& e) {
      rethrowUnderBase(e);
    }
    // past the limit on purpose: the engine refuses it when the job runs, and the study
    // reports the refusal; every other field is checked below
    checks.push_back({schema::canonicalJson(job), true, false});
    setting.swept["dt"] = job.dt;
    setting.swept["kn"] = job.resolved().kn;
    setting.swept["gamma_n"] = job.resolved().gammaN;
    schema::NewJob record;
    record.params = schema::canonicalJson(job);
    record.analysis = canonicalAnalysis;
    record.engineVersion = config.engineVersion;
    record.seed = static_cast<std::int64_t>(job.seed);
    record.hash = jobHash(record.params, config.engineVersion, canonicalAnalysis);
    record.id = record.hash.substr(0, kIdLength);
    record.sweep = schema::canonicalText(setting.swept);
    identity += record.hash + "\n";
    plan.jobs.push_back(std::move(record));
  }
  for (const auto& refusal : askEngineOf(config, checks, std::nullopt).refusals) {
    if (refusal) rethrowUnderBase(*refusal);
  }
  plan.jobs.push_back(probeJob(plan.jobs, base, config));
  plan.sweptKeys = {"series", "steps_per_collision", "kn_factor"};
  plan.study.id = sha256Hex(identity).substr(0, kIdLength);
  plan.study.name = name;
  plan.study.spec = schema::canonicalText(spec);
  return plan;
}

namespace {

/// The top-level fields of a study spec, each checked for its type.
struct StudyFields {
  std::string name;
  json::object base;
  json::object sweep;
  json::object analysis;
  std::string executorRequest;
  std::string kind = kStudyKindSweep;
  const json::value* speedAccuracy = nullptr;
  const json::array* series = nullptr;  ///< a study of several scenes; null: base + sweep
};

StudyFields studyFields(const json::object& root, const PlannerConfig& config) {
  StudyFields f;
  for (const auto& [key, value] : root) {
    if (key == "name") {
      if (!value.is_string()) throw ConfigError("name", "name must be a string");
      f.name = std::string(value.get_string());
      if (f.name.size() > StudyLimits::kMaxNameLength) {
        throw ConfigError("name", "name is longer than " +
                                      std::to_string(StudyLimits::kMaxNameLength) + " characters");
      }
    } else if (key == "base") {
      f.base = requireObject(value, "base");
    } else if (key == "sweep") {
      f.sweep = requireObject(value, "sweep");
    } else if (key == "analysis") {
      f.analysis = requireObject(value, "analysis");
    } else if (key == "executor") {
      f.executorRequest = executorRequestFromJson(value, config.executors);
    } else if (key == "kind") {
      if (!value.is_string() || (value.get_string() != kStudyKindSweep &&
                                 value.get_string() != kStudyKindSpeedAccuracy)) {
        throw ConfigError("kind", "kind must be \"sweep\" or \"speed-accuracy\"");
      }
      f.kind = std::string(value.get_string());
    } else if (key == "speed_accuracy") {
      requireObject(value, "speed_accuracy");
      f.speedAccuracy = &value;
    } else if (key == "series") {
      if (!value.is_array() || value.get_array().empty()) {
        throw ConfigError("series", "series must be a non-empty array of {name, base, sweep}");
      }
      f.series = &value.get_array();
    } else {
      throw ConfigError(std::string(key), "unknown field " + std::string(key));
    }
  }
  if (f.series != nullptr) {
    if (root.contains("base") || root.contains("sweep")) {
      throw ConfigError(root.contains("base") ? "base" : "sweep",
                        "a study with series takes its base and sweep in each series");
    }
    return f;
  }
  if (!f.base.contains("threads") && !f.sweep.contains("threads")) {
    f.base["threads"] = config.defaultThreads;
  }
  return f;
}

/// The sweep's axes in key order (plan.sweptKeys gets their names); throws when the product
/// exceeds StudyLimits::kMaxJobs.
std::vector<const json::array*> sweepAxes(const json::object& sweep,
                                          std::vector<std::string>& sweptKeys,
                                          const std::string& prefix) {
  std::size_t combinations = 1;
  std::vector<const json::array*> axes;
  for (const auto& [key, values] : sweep) {
    const std::string field = prefix + "sweep." + std::string(key);
    if (!values.is_array() || values.get_array().empty()) {
      throw ConfigError(field, field + " must be a non-empty array of values");
    }
    combinations *= values.get_array().size();
    if (combinations > StudyLimits::kMaxJobs) {
      throw ConfigError(prefix + "sweep", "the sweep expands to more than " +
                                              std::to_string(StudyLimits::kMaxJobs) + " jobs");
    }
    sweptKeys.emplace_back(key);
    axes.push_back(&values.get_array());
  }
  return axes;
}

/// A job's configuration error named from the study's root ("sweep.mu" for a swept key,
/// "base.mu" otherwise; under a series, "series[2].sweep.mu": `prefix` = "series[2].").
[[noreturn]] void rethrowFromStudyRoot(const ConfigError& e,
                                       const std::vector<std::string>& sweptKeys,
                                       const std::string& prefix = "") {
  const std::string key = topKey(e.field());
  const bool isSwept = std::find(sweptKeys.begin(), sweptKeys.end(), key) != sweptKeys.end();
  const std::string block = isSwept ? "sweep." : "base.";
  throw ConfigError(e.field().empty() ? prefix + "base" : prefix + block + e.field(), e.what());
}

/// One job of a sweep: its fields parsed and checked by schema (the engine's checks follow for
/// all jobs at once).
schema::JobSpec sweepJob(const json::object& fields, const std::vector<std::string>& sweptKeys,
                         const std::string& prefix) {
  try {
    return schema::jobSpecFromJson(fields);
  } catch (const ConfigError& e) {
    rethrowFromStudyRoot(e, sweptKeys, prefix);
  }
}

/// The jobs of one base + sweep: the Cartesian product (the last key varying fastest), each
/// checked by schema, with the engine check it still needs and the swept values it records.
struct SweepExpansion {
  std::vector<std::string> sweptKeys;
  std::vector<schema::NewJob> jobs;
  std::vector<EngineJobCheck> checks;
};

SweepExpansion expandSweep(const json::object& base, const json::object& sweep,
                           const std::string& canonicalAnalysis, const std::string& executorRequest,
                           const PlannerConfig& config, const std::string& prefix) {
  SweepExpansion out;
  const std::vector<const json::array*> axes = sweepAxes(sweep, out.sweptKeys, prefix);
  std::vector<std::size_t> index(axes.size(), 0);
  bool more = true;
  while (more) {
    json::object fields = base;
    for (std::size_t a = 0; a < axes.size(); ++a) fields[out.sweptKeys[a]] = (*axes[a])[index[a]];
    const schema::JobSpec job = sweepJob(fields, out.sweptKeys, prefix);
    // a scene LAMMPS cannot model identically is a 400 now, not a failed job later
    out.checks.push_back({schema::canonicalJson(job), false, true});
    schema::NewJob record;
    record.params = schema::canonicalJson(job);
    const json::value params = schema::toJson(job);
    json::object swept;
    for (const auto& key : out.sweptKeys) {
      const json::value* v = params.get_object().if_contains(key);
      swept[key] = v != nullptr ? *v : fields[key];
    }
    record.analysis = canonicalAnalysis;
    record.engineVersion = config.engineVersion;
    record.seed = static_cast<std::int64_t>(job.seed);
    record.hash = jobHash(record.params, config.engineVersion, canonicalAnalysis);
    record.id = record.hash.substr(0, kIdLength);
    record.sweep = schema::canonicalText(swept);
    record.executorRequest = executorRequest;
    out.jobs.push_back(std::move(record));
    if (out.jobs.size() > StudyLimits::kMaxJobs) {
      throw ConfigError(prefix + "sweep", "the sweep expands to more than " +
                                              std::to_string(StudyLimits::kMaxJobs) + " jobs");
    }
    // next combination: the last sweep key varies fastest
    more = false;
    for (std::size_t a = axes.size(); a-- > 0;) {
      if (++index[a] < axes[a]->size()) {
        more = true;
        break;
      }
      index[a] = 0;
    }
  }
  return out;
}

bool isSeriesName(const std::string& name) {
  return !name.empty() && name.size() <= StudyLimits::kMaxSeriesNameLength &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
         });
}

/// One entry of "series": its name (checked), base and sweep objects; the field named from
/// the study root (prefix "series[K].") on error.
std::tuple<std::string, json::object, json::object> seriesEntry(const json::object& entry,
                                                                const std::string& prefix) {
  std::string name;
  json::object base, sweep;
  for (const auto& [key, value] : entry) {
    if (key == "name") {
      if (!value.is_string() || !isSeriesName(std::string(value.get_string()))) {
        throw ConfigError(prefix + "name", prefix + "name must be 1 to " +
                                               std::to_string(StudyLimits::kMaxSeriesNameLength) +
                                               " letters, digits, '_' or '-'");
      }
      name = std::string(value.get_string());
    } else if (key == "base") {
      base = requireObject(value, prefix + "base");
    } else if (key == "sweep") {
      sweep = requireObject(value, prefix + "sweep");
    } else {
      throw ConfigError(prefix + std::string(key), "unknown field " + prefix + std::string(key));
    }
  }
  if (name.empty()) throw ConfigError(prefix + "name", prefix + "name is required");
  if (sweep.contains("series")) {
    throw ConfigError(prefix + "sweep.series", prefix + "sweep.series: \"series\" is no job field");
  }
  return {name, base, sweep};
}

/// A study of several scenes: each series planned as a base + sweep of its own, every job's
/// membership recording {"series": name, swept values}. A job that an earlier series already
/// holds is one job of the study: its first membership lists the later ones under "also".
StudyPlan planSeries(const StudyFields& f, const json::value& spec, const PlannerConfig& config) {
  StudyPlan plan;
  const std::string canonicalAnalysis = schema::canonicalText(f.analysis);
  std::string identity = "granular-study\n" + f.name + "\n" + canonicalAnalysis + "\nseries\n";
  std::vector<EngineJobCheck> checks;
  std::vector<std::string> checkPrefix;
  std::vector<std::vector<std::string>> checkKeys;
  std::map<std::string, std::size_t> jobIndex;  // hash -> index in plan.jobs
  std::set<std::string> names;
  std::set<std::string> keys{"series"};
  plan.sweptKeys.push_back("series");
  if (f.series->size() > StudyLimits::kMaxSeries) {
    throw ConfigError(
        "series", "a study holds at most " + std::to_string(StudyLimits::kMaxSeries) + " series");
  }
  for (std::size_t s = 0; s < f.series->size(); ++s) {
    const std::string prefix = "series[" + std::to_string(s) + "].";
    const json::value& entry = (*f.series)[s];
    if (!entry.is_object()) {
      throw ConfigError("series[" + std::to_string(s) + "]",
                        "series[" + std::to_string(s) + "] must be an object {name, base, sweep}");
    }
    auto [name, base, sweep] = seriesEntry(entry.get_object(), prefix);
    if (!names.insert(name).second) {
      throw ConfigError(prefix + "name", prefix + "name = \"" + name + "\" is used twice");
    }
    if (!base.contains("threads") && !sweep.contains("threads")) {
      base["threads"] = config.defaultThreads;
    }
    SweepExpansion expansion =
        expandSweep(base, sweep, canonicalAnalysis, f.executorRequest, config, prefix);
    identity += "series " + name + "\n";
    for (std::size_t k = 0; k < expansion.jobs.size(); ++k) {
      schema::NewJob& job = expansion.jobs[k];
      json::object swept = json::parse(job.sweep).as_object();
      json::object membership{{"series", name}};
      for (const auto& [key, value] : swept) {
        membership[key] = value;
        if (keys.insert(std::string(key)).second) plan.sweptKeys.emplace_back(key);
      }
      identity += job.hash + "\n";
      if (const auto seen = jobIndex.find(job.hash); seen != jobIndex.end()) {
        schema::NewJob& first = plan.jobs[seen->second];
        json::object record = json::parse(first.sweep).as_object();
        if (!record.contains("also")) record["also"] = json::array{};
        record["also"].as_array().push_back(membership);
        first.sweep = schema::canonicalText(record);
        continue;
      }
      job.sweep = schema::canonicalText(membership);
      jobIndex[job.hash] = plan.jobs.size();
      checks.push_back(expansion.checks[k]);
      checkPrefix.push_back(prefix);
      checkKeys.push_back(expansion.sweptKeys);
      plan.jobs.push_back(std::move(job));
      if (plan.jobs.size() > StudyLimits::kMaxJobs) {
        throw ConfigError("series", "the series expand to more than " +
                                        std::to_string(StudyLimits::kMaxJobs) + " jobs");
      }
    }
  }
  const auto refusals = askEngineOf(config, checks, std::nullopt).refusals;
  for (std::size_t k = 0; k < refusals.size(); ++k) {
    if (refusals[k]) rethrowFromStudyRoot(*refusals[k], checkKeys[k], checkPrefix[k]);
  }
  plan.study.id = sha256Hex(identity).substr(0, kIdLength);
  plan.study.name = f.name;
  plan.study.spec = schema::canonicalText(spec);
  return plan;
}

}  // namespace

StudyPlan planStudy(const json::value& spec, const PlannerConfig& config) {
  if (!spec.is_object()) throw ConfigError("", "a study spec must be a JSON object");
  const StudyFields f = studyFields(spec.get_object(), config);
  if (f.kind == kStudyKindSpeedAccuracy) {
    if (f.series != nullptr) throw ConfigError("series", "a speed-accuracy study takes no series");
    if (!f.sweep.empty()) throw ConfigError("sweep", "a speed-accuracy study takes no sweep");
    StudyPlan plan = planSpeedAccuracy(f.name, f.base, f.analysis, f.speedAccuracy, spec, config);
    for (schema::NewJob& job : plan.jobs) job.executorRequest = f.executorRequest;
    return plan;
  }
  if (f.speedAccuracy != nullptr) {
    throw ConfigError("speed_accuracy", "speed_accuracy needs \"kind\": \"speed-accuracy\"");
  }

  if (f.series != nullptr) return planSeries(f, spec, config);

  StudyPlan plan;
  const std::string canonicalAnalysis = schema::canonicalText(f.analysis);
  SweepExpansion expansion =
      expandSweep(f.base, f.sweep, canonicalAnalysis, f.executorRequest, config, "");
  plan.sweptKeys = std::move(expansion.sweptKeys);
  plan.jobs = std::move(expansion.jobs);
  std::vector<EngineJobCheck> checks = std::move(expansion.checks);
  std::string identity = "granular-study\n" + f.name + "\n" + canonicalAnalysis + "\n";
  for (const schema::NewJob& job : plan.jobs) identity += job.hash + "\n";
  for (const auto& refusal : askEngineOf(config, checks, std::nullopt).refusals) {
    if (refusal) rethrowFromStudyRoot(*refusal, plan.sweptKeys);
  }
  plan.study.id = sha256Hex(identity).substr(0, kIdLength);
  plan.study.name = f.name;
  plan.study.spec = schema::canonicalText(spec);
  return plan;
}

StudyPlan planStudyText(const std::string& body, const PlannerConfig& config) {
  json::parse_options options;
  options.max_depth = StudyLimits::kMaxJsonDepth;
  json::stream_parser parser({}, options);
  boost::system::error_code ec;
  const std::size_t consumed = parser.write_some(body.data(), body.size(), ec);
  if (!ec) parser.finish(ec);
  if (ec) {
    const std::size_t at = std::min(consumed, body.size());
    const auto line = 1 + std::count(body.begin(), body.begin() + static_cast<long>(at), '\n');
    const auto lastNewline = body.rfind('\n', at == 0 ? 0 : at - 1);
    const std::size_t column =
        lastNewline == std::string::npos || at == 0 ? at + 1 : at - lastNewline;
    throw JsonSyntaxError("the body is not valid JSON (error near line " + std::to_string(line) +
                          ", column " + std::to_string(column) + ")");
  }
  if (consumed < body.size()) {
    const bool trailingSpace =
        std::all_of(body.begin() + static_cast<long>(consumed), body.end(),
                    [](char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; });
    if (!trailingSpace) throw JsonSyntaxError("the body holds more than one JSON value");
  }
  return planStudy(parser.release(), config);
}

}  // namespace granular::server
