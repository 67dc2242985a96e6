#pragma once
/// Errors that end a granctl command, each carrying the exit code it maps to: 0 success,
/// 1 failure (also: no such job or study), 2 usage or input error.

#include <stdexcept>
#include <string>

namespace granular::client {

/// The command did what was asked.
inline constexpr int kExitSuccess = 0;
/// A failure not caused by the input: a job failed, the server erred (5xx) or is unreachable.
inline constexpr int kExitFailure = 1;
/// A usage or input error: bad flag, unknown verb, unreadable or invalid file, 4xx for bad input.
inline constexpr int kExitUsage = 2;

/// An error that ends the command; `what()` is the one line printed after "granctl: ".
class ClientError : public std::runtime_error {
 public:
  ClientError(int exitCode, const std::string& message)
      : std::runtime_error(message), m_exitCode(exitCode) {}

  /// kExitFailure or kExitUsage.
  int exitCode() const noexcept { return m_exitCode; }

 private:
  int m_exitCode;
};

/// The server could not be reached or the connection broke (exit code 1). A watcher retries
/// these while the daemon restarts.
class NetworkError : public ClientError {
 public:
  explicit NetworkError(const std::string& message) : ClientError(kExitFailure, message) {}
};

/// Shorthand for a usage or input error.
inline ClientError usageError(const std::string& message) {
  return ClientError(kExitUsage, message);
}

/// Shorthand for a failure.
inline ClientError failure(const std::string& message) {
  return ClientError(kExitFailure, message);
}

}  // namespace granular::client
