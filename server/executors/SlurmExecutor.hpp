#pragma once
/// The Slurm executor: one `sbatch` per job running the same worker command line in
/// the job's directory on shared storage; one `squeue --json` call per poll interval for all
/// jobs; `scancel` to cancel; jobs tagged (name and comment) so that a restarted daemon adopts
/// them. When Slurm no longer lists a job, the job directory says how it ended: the worker's
/// status.json, else the exit code the batch script recorded, else Slurm's last word.

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "Executor.hpp"

namespace granular::server {

/// The daemon's Slurm settings (granulard --slurm-* flags).
struct SlurmSettings {
  std::string sbatch = "sbatch";  ///< executables (PATH is searched when there is no '/')
  std::string squeue = "squeue";
  std::string scancel = "scancel";
  std::filesystem::path slurmConf;  ///< SLURM_CONF for the commands and the jobs; empty: inherit
  std::string partition;            ///< defaults of jobs whose study does not say; empty: the
  std::string timeLimit;            ///< cluster's defaults
  int cpusPerJob = 0;               ///< 0: the job's engine threads
  double pollSeconds = 5.0;         ///< interval between two squeue calls
  double commandTimeoutSeconds = 60.0;
  std::vector<std::string> extraSbatchArguments;  ///< e.g. "--account=granular"
  /// Names this daemon's jobs in their comment, "granular:<tag>:<job id>", so that two daemons
  /// sharing a cluster never adopt each other's jobs.
  std::string tag = "granular";
};

/// One job of a `squeue --json` listing.
struct SlurmJobInfo {
  std::int64_t jobId = 0;
  std::string name;
  std::string comment;
  std::string state;  ///< "PENDING", "RUNNING", "COMPLETED", "CANCELLED", "TIMEOUT", ...
  std::optional<int> exitCode;
};

/// Parses `squeue --json` (the openapi v0.0.38 layout of Slurm 22.05 and the later ones, where
/// job_state is a list and exit_code an object). Throws std::runtime_error on malformed text.
std::vector<SlurmJobInfo> parseSqueueJson(const std::string& text);

/// True for the states of a job that will not run again (COMPLETED, FAILED, CANCELLED,
/// TIMEOUT, NODE_FAIL, OUT_OF_MEMORY, BOOT_FAIL, DEADLINE, PREEMPTED).
bool isTerminalSlurmState(const std::string& state);

/// Validates a Slurm time limit: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS, or
/// "infinite"/"unlimited".
bool isValidSlurmTimeLimit(const std::string& text);

/// Validates a partition name (letters, digits, '_', '-', '.'; several separated by commas).
bool isValidSlurmPartition(const std::string& text);

/// The body of the batch script that runs `spec` (exported for tests).
std::string slurmBatchScript(const LaunchSpec& spec);

/// Runs workers as Slurm batch jobs. Thread-safe.
class SlurmExecutor : public Executor {
 public:
  explicit SlurmExecutor(SlurmSettings settings);
  ~SlurmExecutor() override;

  std::string name() const override { return "slurm"; }
  std::unique_ptr<Execution> start(const LaunchSpec& spec, std::error_code& error,
                                   std::string& message) override;
  bool survivesDaemon() const override { return true; }
  std::unique_ptr<Execution> adopt(const LaunchSpec& spec, const AdoptHint& hint) override;
  double pollIntervalSeconds() const override { return m_settings.pollSeconds; }
  void poll() override;

  const SlurmSettings& settings() const { return m_settings; }
  /// The comment a job of this daemon carries.
  std::string comment(const std::string& jobId) const;
  /// squeue calls made so far (one per poll with jobs to follow, one per adoption burst).
  std::int64_t squeueCalls() const;

  /// What the executor knows of one Slurm job (shared with its Execution).
  struct Tracked;

 private:
  using Clock = std::chrono::steady_clock;
  std::vector<std::string> commandEnvironment() const;
  /// Calls squeue once; false (and logs) on failure.
  bool refreshListing(Clock::time_point& startedAt);
  std::unique_ptr<Execution> follow(const LaunchSpec& spec, std::int64_t slurmJobId,
                                    Clock::time_point knownSince);
  void cancelJob(std::int64_t slurmJobId);

  SlurmSettings m_settings;
  mutable std::mutex m_mutex;
  std::map<std::int64_t, std::shared_ptr<Tracked>> m_tracked;
  std::vector<SlurmJobInfo> m_listing;  ///< the last successful squeue
  std::optional<Clock::time_point> m_listingAt;
  std::int64_t m_squeueCalls = 0;
  std::mutex m_pollMutex;  ///< one squeue at a time
  friend class SlurmExecution;
};

}  // namespace granular::server
