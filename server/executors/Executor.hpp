#pragma once
/// The executor seam (CONVENTIONS "Seams"): one interface to start a worker, follow its
/// output, signal it and collect its exit; a local-process implementation here, Slurm later.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

namespace granular::server {

/// How to run one worker process.
struct LaunchSpec {
  std::filesystem::path program;       ///< the granular-worker executable
  std::vector<std::string> arguments;  ///< argv[1..]
  std::filesystem::path logFile;       ///< stderr is appended here
  std::filesystem::path lockFile;      ///< held (flock) by the worker for its whole life
  std::vector<std::string> environment;  ///< extra NAME=value entries
};

/// How a worker process ended.
struct ExitStatus {
  bool exited = false;  ///< normal exit (then `code`), else killed by `signal`
  int code = 0;
  int signal = 0;
  /// "exit code 1", "killed by signal 9 (SIGKILL)".
  std::string describe() const;
};

/// One running worker.
class Execution {
 public:
  virtual ~Execution() = default;
  virtual std::int64_t pid() const = 0;
  /// Blocks for the next line of the worker's stdout (without the newline); false at the end.
  virtual bool readLine(std::string& line) = 0;
  /// Blocks until the worker has exited and returns how it ended.
  virtual ExitStatus wait() = 0;
  /// Sends a signal (SIGTERM: checkpoint and stop; SIGKILL: cancel) if still running.
  virtual void signal(int signalNumber) = 0;
};

/// Starts workers.
class Executor {
 public:
  virtual ~Executor() = default;
  /// The executor's name as stored with the job ("local").
  virtual std::string name() const = 0;
  /// Starts a worker; on failure returns null and sets `error`.
  virtual std::unique_ptr<Execution> start(const LaunchSpec& spec, std::error_code& error) = 0;
};

/// Runs workers as child processes of the daemon. Each child gets its own process group, dies
/// with SIGTERM when the daemon dies (so it checkpoints), inherits no descriptor but its
/// stdout pipe, stderr log and lock file, and holds an exclusive flock on the lock file.
class LocalExecutor : public Executor {
 public:
  std::string name() const override { return "local"; }
  std::unique_ptr<Execution> start(const LaunchSpec& spec, std::error_code& error) override;
};

/// Exit code of a child that could not take its job's lock (another worker holds it).
inline constexpr int kExitLockHeld = 75;
/// Exit code of a child whose exec failed.
inline constexpr int kExitExecFailed = 127;

}  // namespace granular::server
