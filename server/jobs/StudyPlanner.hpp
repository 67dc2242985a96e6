#pragma once
/// Expands a study spec (DESIGN §5) into its jobs: the Cartesian product of the sweep applied
/// to the base block, each validated and given its identity hash.

#include <boost/json/value.hpp>
#include <stdexcept>
#include <string>
#include <vector>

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
};

/// What the planner needs from the daemon's configuration.
struct PlannerConfig {
  std::string engineVersion;
  int defaultThreads = 1;  ///< engine threads of jobs whose spec does not say
  /// Executors a study may name in its "executor" block; empty: "local" only.
  std::vector<std::string> executors;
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

/// Plans a study from its JSON spec. Throws schema::ConfigError naming the field as a dotted
/// path from the study's root ("base.mu", "sweep.seed", "analysis", "name", "executor.kind").
/// The executor block does not enter a job's identity: the same job gives the same contacts
/// wherever it runs.
StudyPlan planStudy(const boost::json::value& spec, const PlannerConfig& config);

/// Parses the request body first; a syntax error throws JsonSyntaxError.
StudyPlan planStudyText(const std::string& body, const PlannerConfig& config);

/// Canonical JSON text of any value: object keys sorted, numbers in shortest round-trip form.
std::string canonicalValue(const boost::json::value& value);

/// JSON text of any value in its own key order, numbers in shortest round-trip form ("0.64",
/// not Boost.JSON's "6.4E-1"); non-finite numbers as null.
std::string jsonText(const boost::json::value& value);

/// The identity hash of a job: SHA-256 of canonical params, engine version and analysis.
std::string jobHash(const std::string& canonicalParams, const std::string& engineVersion,
                    const std::string& canonicalAnalysis);

/// Length of a public id (a prefix of the hash).
inline constexpr std::size_t kIdLength = 16;

}  // namespace granular::server
