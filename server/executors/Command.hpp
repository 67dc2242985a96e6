#pragma once
/// Runs a short external command (sbatch, squeue, scancel) and collects its output: no shell,
/// no inherited descriptors, a time limit.

#include <string>
#include <system_error>
#include <vector>

namespace granular::server {

/// What a command did.
struct CommandResult {
  std::error_code startError;  ///< set when it could not be started at all
  bool exited = false;         ///< it exited (then `code`); false: killed or not started
  int code = -1;
  bool timedOut = false;  ///< killed at the time limit
  std::string out;        ///< its stdout
  std::string err;        ///< its stderr
  bool ok() const { return !startError && exited && code == 0; }
  /// One line for logs and error messages: "exit code 1: sbatch: error: ...".
  std::string describe() const;
};

/// Runs argv[0] (searched in PATH when it has no '/') with argv[1..], the daemon's environment
/// plus `environment` (NAME=value, overriding), stdin from /dev/null, and kills it after
/// `timeoutSeconds`.
CommandResult runCommand(const std::vector<std::string>& argv,
                         const std::vector<std::string>& environment, double timeoutSeconds);

}  // namespace granular::server
