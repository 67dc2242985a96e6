#include "StudyPlanner.hpp"

#include <boost/json.hpp>
#include <algorithm>
#include <cmath>

#include "Sha256.hpp"
#include "executors/SlurmExecutor.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpecJson.hpp"

#if GRANULAR_HAVE_ENGINE
#include "granular/engine/SceneSpec.hpp"
#include "granular/lammps/LammpsModel.hpp"
#endif

namespace granular::server {

namespace json = boost::json;
using schema::ConfigError;

namespace {

void appendJson(std::string& out, const json::value& v, bool sortKeys) {
  switch (v.kind()) {
    case json::kind::null: out += "null"; break;
    case json::kind::bool_: out += v.get_bool() ? "true" : "false"; break;
    case json::kind::int64: out += std::to_string(v.get_int64()); break;
    case json::kind::uint64: out += std::to_string(v.get_uint64()); break;
    case json::kind::double_:
      // JSON has no NaN or infinity; the parser never produces them, computed values might
      out += std::isfinite(v.get_double()) ? schema::formatNumber(v.get_double()) : "null";
      break;
    case json::kind::string: out += json::serialize(v); break;
    case json::kind::array: {
      out += '[';
      bool first = true;
      for (const auto& e : v.get_array()) {
        if (!first) out += ',';
        first = false;
        appendJson(out, e, sortKeys);
      }
      out += ']';
      break;
    }
    case json::kind::object: {
      std::vector<std::pair<std::string_view, const json::value*>> items;
      for (const auto& [k, e] : v.get_object()) items.emplace_back(k, &e);
      if (sortKeys) {
        std::sort(items.begin(), items.end(),
                  [](const auto& a, const auto& b) { return a.first < b.first; });
      }
      out += '{';
      bool first = true;
      for (const auto& [k, e] : items) {
        if (!first) out += ',';
        first = false;
        out += json::serialize(json::string_view(k.data(), k.size()));
        out += ':';
        appendJson(out, *e, sortKeys);
      }
      out += '}';
      break;
    }
  }
}

const json::object& requireObject(const json::value& v, const std::string& field) {
  if (!v.is_object()) throw ConfigError(field, field + " must be an object");
  return v.get_object();
}

/// The top-level key of a dotted field path.
std::string topKey(const std::string& field) { return field.substr(0, field.find('.')); }

}  // namespace

std::string canonicalValue(const json::value& value) {
  std::string out;
  appendJson(out, value, true);
  return out;
}

std::string jsonText(const json::value& value) {
  std::string out;
  appendJson(out, value, false);
  return out;
}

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
      throw ConfigError(field, field + " = \"" + kind +
                                   "\": this daemon has no " + kind +
                                   " executor (see granulard --slurm-* options)");
    }
  };
  json::object request;
  if (value.is_string()) {
    const std::string kind(value.get_string());
    checkKind(kind, "executor");
    request["kind"] = kind;
    return canonicalValue(request);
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
        throw ConfigError(field, field + " must be a Slurm partition name (letters, digits, "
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
        throw ConfigError(field, field + " must be minutes (a positive integer) or a Slurm time "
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
  return canonicalValue(request);
}

StudyPlan planStudy(const json::value& spec, const PlannerConfig& config) {
  if (!spec.is_object()) throw ConfigError("", "a study spec must be a JSON object");
  const json::object& root = spec.get_object();
  std::string name;
  json::object base;
  json::object sweep;
  json::object analysis;
  std::string executorRequest;
  for (const auto& [key, value] : root) {
    if (key == "name") {
      if (!value.is_string()) throw ConfigError("name", "name must be a string");
      name = std::string(value.get_string());
      if (name.size() > StudyLimits::kMaxNameLength) {
        throw ConfigError("name", "name is longer than " +
                                      std::to_string(StudyLimits::kMaxNameLength) + " characters");
      }
    } else if (key == "base") {
      base = requireObject(value, "base");
    } else if (key == "sweep") {
      sweep = requireObject(value, "sweep");
    } else if (key == "analysis") {
      analysis = requireObject(value, "analysis");
    } else if (key == "executor") {
      executorRequest = executorRequestFromJson(value, config.executors);
    } else {
      throw ConfigError(std::string(key), "unknown field " + std::string(key));
    }
  }
  if (!base.contains("threads") && !sweep.contains("threads")) {
    base["threads"] = config.defaultThreads;
  }

  StudyPlan plan;
  std::size_t combinations = 1;
  std::vector<const json::array*> axes;
  for (const auto& [key, values] : sweep) {
    const std::string field = "sweep." + std::string(key);
    if (!values.is_array() || values.get_array().empty()) {
      throw ConfigError(field, field + " must be a non-empty array of values");
    }
    combinations *= values.get_array().size();
    if (combinations > StudyLimits::kMaxJobs) {
      throw ConfigError("sweep", "the sweep expands to more than " +
                                     std::to_string(StudyLimits::kMaxJobs) + " jobs");
    }
    plan.sweptKeys.emplace_back(key);
    axes.push_back(&values.get_array());
  }

  const std::string canonicalAnalysis = canonicalValue(analysis);
  std::string identity = "granular-study\n" + name + "\n" + canonicalAnalysis + "\n";
  std::vector<std::size_t> index(axes.size(), 0);
  for (std::size_t n = 0; n < combinations; ++n) {
    json::object fields = base;
    json::object swept;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      fields[plan.sweptKeys[a]] = (*axes[a])[index[a]];
    }
    schema::JobSpec job;
    try {
      job = schema::jobSpecFromJson(fields);
#if GRANULAR_HAVE_ENGINE
      const engine::SceneSpec scene = engine::sceneSpecFromJob(job);
      engine::validateScene(scene);
      // a scene LAMMPS cannot model identically is a 400 now, not a failed job later
      if (job.engine == schema::EngineKind::Lammps) lammps::checkLammpsCanModel(scene);
#endif
    } catch (const ConfigError& e) {
      const std::string key = topKey(e.field());
      const bool isSwept = std::find(plan.sweptKeys.begin(), plan.sweptKeys.end(), key) !=
                           plan.sweptKeys.end();
      const std::string prefix = isSwept ? "sweep." : "base.";
      throw ConfigError(e.field().empty() ? "base" : prefix + e.field(), e.what());
    }
    schema::NewJob record;
    record.params = schema::canonicalJson(job);
    const json::value params = schema::toJson(job);
    for (const auto& key : plan.sweptKeys) {
      const json::value* v = params.get_object().if_contains(key);
      swept[key] = v != nullptr ? *v : fields[key];
    }
    record.analysis = canonicalAnalysis;
    record.engineVersion = config.engineVersion;
    record.seed = static_cast<std::int64_t>(job.seed);
    record.hash = jobHash(record.params, config.engineVersion, canonicalAnalysis);
    record.id = record.hash.substr(0, kIdLength);
    record.sweep = canonicalValue(swept);
    record.executorRequest = executorRequest;
    identity += record.hash + "\n";
    plan.jobs.push_back(std::move(record));
    // next combination: the last sweep key varies fastest
    for (std::size_t a = axes.size(); a-- > 0;) {
      if (++index[a] < axes[a]->size()) break;
      index[a] = 0;
    }
  }
  plan.study.id = sha256Hex(identity).substr(0, kIdLength);
  plan.study.name = name;
  plan.study.spec = canonicalValue(spec);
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
    const std::size_t column = lastNewline == std::string::npos || at == 0 ? at + 1 : at - lastNewline;
    throw JsonSyntaxError("the body is not valid JSON (error near line " + std::to_string(line) +
                              ", column " + std::to_string(column) + ")");
  }
  if (consumed < body.size()) {
    const bool trailingSpace = std::all_of(body.begin() + static_cast<long>(consumed), body.end(),
                                           [](char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t'; });
    if (!trailingSpace) throw JsonSyntaxError("the body holds more than one JSON value");
  }
  return planStudy(parser.release(), config);
}

}  // namespace granular::server
