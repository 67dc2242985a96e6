#pragma once
/// The executor seam: one interface to start a worker, follow its
/// output, poll, cancel it and adopt it again after a daemon restart; a local-process
/// implementation (LocalExecutor.cpp) and a Slurm one (SlurmExecutor.hpp).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

namespace granular::server {

/// What a job asks of the machine that runs it. The local executor ignores all of it; the
/// Slurm executor turns it into sbatch options.
struct ResourceRequest {
  std::string partition;  ///< Slurm partition; empty: the cluster's default
  std::string timeLimit;  ///< Slurm time limit ("30", "2:00:00", "1-12"); empty: the default
  int cpus = 1;           ///< cores for the one task of the job
};

/// How to run one worker process. Any command line works: the executors know nothing of
/// granular-worker's own options.
struct LaunchSpec {
  std::string jobId;                     ///< the granular job id (Slurm job name and tag)
  std::filesystem::path jobDirectory;    ///< the job's directory (on shared storage for Slurm)
  std::filesystem::path program;         ///< the executable (granular-worker)
  std::vector<std::string> arguments;    ///< argv[1..]
  std::filesystem::path logFile;         ///< stderr is appended here
  std::filesystem::path lockFile;        ///< held (flock) by the worker for its whole life
  std::vector<std::string> environment;  ///< extra NAME=value entries
  ResourceRequest resources;
};

/// How a worker ended.
struct ExitStatus {
  bool exited = false;  ///< normal exit (then `code`), else killed by `signal` (0: unknown)
  int code = 0;
  int signal = 0;
  /// The daemon let go of a worker that goes on without it (a Slurm job at shutdown): the job
  /// stays `running` and the next daemon adopts it.
  bool detached = false;
  /// The scheduler's account when it has one ("Slurm job 12 ended TIMEOUT").
  std::string reason;
  /// "exit code 1", "killed by signal 9 (SIGKILL)", "Slurm job 12 ended NODE_FAIL".
  std::string describe() const;
};

/// One running worker.
class Execution {
 public:
  virtual ~Execution() = default;
  /// The local process id (0 when the worker is not a child of the daemon).
  virtual std::int64_t pid() const = 0;
  /// The Slurm job id, for workers run by Slurm.
  virtual std::optional<std::int64_t> slurmJobId() const { return std::nullopt; }
  /// Blocks for the next line of the worker's stdout (without the newline); false at the end.
  virtual bool readLine(std::string& line) = 0;
  /// Blocks until the worker has ended and returns how.
  virtual ExitStatus wait() = 0;
  /// The job was cancelled: stop the worker now, without a checkpoint.
  virtual void cancel() = 0;
  /// The daemon stops. A local worker gets SIGTERM (checkpoints, exits 3); a Slurm job is left
  /// running, and readLine/wait return at once (wait() says `detached`).
  virtual void release() = 0;
  /// release() was not enough within the grace time: a local worker is killed.
  virtual void abandon() = 0;
  /// The reaper's question: when the worker has died but processes it started still hold its
  /// output open (so that readLine blocks), kill them; true when it did.
  virtual bool killOrphans() { return false; }
};

/// What a previous daemon recorded about a job it left running.
struct AdoptHint {
  std::optional<std::int64_t> slurmJobId;
};

/// Starts workers.
class Executor {
 public:
  virtual ~Executor() = default;
  /// The executor's name as stored with the job ("local", "slurm").
  virtual std::string name() const = 0;
  /// Starts a worker; on failure returns null and sets `error` (and `message`, when known).
  virtual std::unique_ptr<Execution> start(const LaunchSpec& spec, std::error_code& error,
                                           std::string& message) = 0;
  /// True when workers outlive the daemon (Slurm jobs), so that a restarted daemon adopts
  /// them instead of starting them again.
  virtual bool survivesDaemon() const { return false; }
  /// Follows a worker a previous daemon started for `spec.jobId`; null when there is none to
  /// follow (the job is then started again, resuming from its checkpoint).
  virtual std::unique_ptr<Execution> adopt(const LaunchSpec& /*spec*/, const AdoptHint& /*hint*/) {
    return nullptr;
  }
  /// Seconds between two poll() calls; 0: never polled.
  virtual double pollIntervalSeconds() const { return 0.0; }
  /// Learns the state of every worker at once (Slurm: one squeue call for all jobs).
  virtual void poll() {}
};

/// Runs workers as child processes of the daemon. Each child gets its own process group, dies
/// with SIGTERM when the daemon dies (so it checkpoints), inherits no descriptor but its
/// stdout pipe, stderr log and lock file, and holds an exclusive flock on the lock file.
class LocalExecutor : public Executor {
 public:
  /// How much nicer than the daemon a worker runs by default: the API stays responsive while
  /// the workers use every core.
  static constexpr int kDefaultNiceOffset = 10;
  /// Workers run at the daemon's niceness plus `niceOffset` (0..19; the kernel caps the sum
  /// at 19), so a daemon started under `nice -n 19` never gets higher-priority workers.
  explicit LocalExecutor(int niceOffset = kDefaultNiceOffset) : m_niceOffset(niceOffset) {}
  std::string name() const override { return "local"; }
  std::unique_ptr<Execution> start(const LaunchSpec& spec, std::error_code& error,
                                   std::string& message) override;

 private:
  int m_niceOffset;
};

/// Exit code of a child that could not take its job's lock (another worker holds it).
inline constexpr int kExitLockHeld = 75;
/// Exit code of a child whose exec failed.
inline constexpr int kExitExecFailed = 127;

}  // namespace granular::server
