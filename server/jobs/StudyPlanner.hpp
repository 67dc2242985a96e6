#pragma once
/// Expands a study spec into its jobs: the Cartesian product of the sweep applied to the base
/// block, each validated (by schema, then by the engine through `granular-worker check`) and
/// given its identity hash.

#include <boost/json/object.hpp>
#include <boost/json/value.hpp>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "EngineChecks.hpp"
#include "granular/schema/CanonicalJson.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// The request body is not JSON (or not one JSON value). The message gives the position only,
/// never the parser's own text.
class JsonSyntaxError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Limits of a study spec.
struct StudyLimits {
  static constexpr std::size_t kMaxJobs = 1000;
  static constexpr std::size_t kMaxNameLength = 200;
  static constexpr int kMaxJsonDepth = 16;
  static constexpr std::size_t kMaxSeries = 32;            ///< entries of "series"
  static constexpr std::size_t kMaxSeriesNameLength = 64;  ///< a series' "name"
};

/// What the planner needs from the daemon's configuration.
struct PlannerConfig {
  std::string engineVersion;
  int defaultThreads = 1;  ///< engine threads of jobs whose spec does not say
  /// Executors a study may name in its "executor" block; empty: "local" only.
  std::vector<std::string> executors;
  /// granular-worker, asked (`check`) whether the engine accepts each job and for the collision
  /// times of a speed-accuracy study; empty: a study cannot be planned.
  std::filesystem::path worker;
  /// Answers the engine's checks in place of `worker` when set (the fuzz targets, which plan
  /// thousands of studies a second, cannot start a process for each).
  std::function<EngineCheckAnswer(const std::vector<EngineJobCheck>&,
                                  const std::optional<CollisionTimeRequest>&)>
      engineChecks;
};

/// Limits of a study's "executor" block.
struct ExecutorLimits {
  static constexpr int kMaxCpusPerJob = 1024;
};

/// Parses a study's "executor" block: "local" | "slurm", or {"kind": "slurm", "partition":
/// "debug", "time_limit": "00:30:00" (or minutes as a number), "cpus_per_job": 2}. Returns its
/// canonical JSON. Throws schema::ConfigError naming "executor.<key>".
std::string executorRequestFromJson(const boost::json::value& value,
                                    const std::vector<std::string>& available);

/// A study ready to insert.
struct StudyPlan {
  schema::StudyRecord study;
  std::vector<schema::NewJob> jobs;
  std::vector<std::string> sweptKeys;  ///< in sweep order
};

/// The series of a speed-accuracy study's probe job (its study membership's "series").
inline constexpr const char* kProbeSeries = "probe";

/// Study kinds (the spec's "kind"): a Cartesian sweep (the default) or a speed-accuracy study.
inline constexpr const char* kStudyKindSweep = "sweep";
inline constexpr const char* kStudyKindSpeedAccuracy = "speed-accuracy";

/// The "speed_accuracy" block of a speed-accuracy study. dt = t_col / s for each s of
/// stepsPerCollision (t_col: the base scene's binary collision at 1 d/tau, measured by the
/// engine); kn softened by each factor with gamma_n scaled by its square root (the same
/// restitution) and dt keeping the base's steps per collision; one reference job at
/// referenceStepsPerCollision.
struct SpeedAccuracyOptions {
  std::vector<double> stepsPerCollision{1.5, 2, 3, 6, 12, 25, 50, 100, 200};  ///< sorted
  std::vector<double> knFactors{0.01, 0.02, 0.05, 0.1, 0.2, 0.5};             ///< sorted
  double referenceStepsPerCollision = 400;
  /// One more job: the dt-series setting nearest the base dt, with seed + 1. Its errors against
  /// the reference are those of the pour's chaos alone, the floor below which a setting's
  /// error in the packing's quantities means nothing.
  bool seedRun = true;
};

/// Parses and checks a speed_accuracy block (null: the defaults); errors name
/// "speed_accuracy.<key>".
SpeedAccuracyOptions speedAccuracyOptionsFromJson(const boost::json::value* value);

/// Expands a speed-accuracy study: the reference job, the dt series and the kn series, each an
/// ordinary job whose study membership records {"series" (reference | dt | seed | kn),
/// "steps_per_collision" | "kn_factor",
/// "dt", "kn", "gamma_n"}. Jobs past the stability limit are planned: the engine refuses them
/// when they run. Last comes the study's probe job (series "probe", run by `granular-worker
/// probe`): the restitution of every setting and the stability map of the base k_n, stored
/// like any result; it does not enter the study's identity. Throws ConfigError as planStudy
/// does.
StudyPlan planSpeedAccuracy(const std::string& name, const boost::json::object& base,
                            const boost::json::object& analysis, const boost::json::value* options,
                            const boost::json::value& spec, const PlannerConfig& config);

/// Plans a study from its JSON spec. Throws schema::ConfigError naming the field as a dotted
/// path from the study's root ("base.mu", "sweep.seed", "analysis", "name", "executor.kind",
/// "series[2].base.n"). A spec with "series" (a list of {"name", "base", "sweep"}, instead of
/// a top-level base and sweep) plans each series like a base + sweep under the shared analysis
/// and executor; each job's membership records {"series": name, its swept values}, and a job
/// that several series hold is one job whose first membership lists the others under "also"
/// (each {"series", swept values}).
/// The executor block does not enter a job's identity: the same job gives the same contacts
/// wherever it runs.
StudyPlan planStudy(const boost::json::value& spec, const PlannerConfig& config);

/// Parses the request body first; a syntax error throws JsonSyntaxError.
StudyPlan planStudyText(const std::string& body, const PlannerConfig& config);

/// The HTTP layer writes its responses with schema's one JSON writer.
using schema::jsonText;

/// The identity hash of a job: SHA-256 of canonical params, engine version and analysis.
std::string jobHash(const std::string& canonicalParams, const std::string& engineVersion,
                    const std::string& canonicalAnalysis);

/// Length of a public id (a prefix of the hash).
inline constexpr std::size_t kIdLength = 16;

}  // namespace granular::server
