#pragma once
/// granulard's settings: its command-line flags and their config-file equivalents.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "http/Access.hpp"

namespace granular::server {

/// Everything the daemon is configured with.
struct DaemonConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8470;
  std::filesystem::path dataDir = "granular-data";
  int jobs = 1;     ///< concurrent workers
  int threads = 1;  ///< engine threads of a job whose spec does not say
  /// --token-file: a file holding the token; empty: DATA/token (created on the first start).
  std::filesystem::path tokenFile;
  std::string token;    ///< read from tokenFile (DATA/token is read by the daemon, locked)
  bool noAuth = false;  ///< --no-auth: no token at all (loopback only, loudly warned)
  /// Names besides the listen address and the loopback names that the Host header may carry.
  std::vector<std::string> allowedHosts;
  /// quota: the largest `threads` of one job
  int maxThreadsPerJob = QuotaLimits::kDefaultMaxThreadsPerJob;
  /// quota: the largest sum of n x settle.max_time / dt over the queued and running jobs
  double maxQueuedParticleSteps = QuotaLimits::kDefaultMaxQueuedParticleSteps;
  std::filesystem::path worker;  ///< granular-worker; default next to granulard
  int maxAttempts = 3;
  double checkpointEverySeconds = 5.0;
  int httpThreads = 4;
  std::size_t maxBodyBytes = 1 << 20;
  double queryTimeoutSeconds = 2.0;
  int queryMaxRows = 10000;
  bool keepFiles = false;
  /// No job starts while the job directories' file system has less free [bytes].
  std::uint64_t minFreeBytes = std::uint64_t{256} << 20;
  /// The dashboard's files (served at /); default: `web` next to granulard (the build tree),
  /// else `../share/granular/web` from it (an installed tree).
  std::filesystem::path webRoot;
  int workerNice = 10;  ///< workers run at the daemon's niceness plus this

  /// The executor of studies that name none: "local" or "slurm".
  std::string executor = "local";
  /// Slurm (the executor is offered when sbatch is found, and required by --executor slurm).
  std::string slurmSbatch = "sbatch";
  std::string slurmSqueue = "squeue";
  std::string slurmScancel = "scancel";
  std::filesystem::path slurmConf;     ///< SLURM_CONF for the Slurm commands; empty: inherit
  std::filesystem::path slurmJobRoot;  ///< shared job directories; empty: DATA/jobs
  std::string slurmPartition;
  std::string slurmTimeLimit;
  int slurmCpusPerJob = 0;         ///< 0: the job's engine threads
  double slurmPollInterval = 5.0;  ///< seconds between two squeue calls
  int slurmMaxJobs = 200;          ///< jobs handed to Slurm at once
  std::vector<std::string> slurmSbatchArgs;
  std::string slurmTag;  ///< comment tag of this daemon's jobs; empty: from DATA
};

/// Environment variable naming the data directory (the default of --data-dir; granctl and the
/// Python client read the token from the same place).
inline constexpr const char* kDataDirEnv = "GRANULAR_DATA_DIR";

/// Parses the command line (and a --config file, TOML/INI with the flags' long names as keys).
/// Returns the config, or nullopt after printing help or an error (`exitCode` is then set).
std::optional<DaemonConfig> parseDaemonConfig(int argc, char** argv, int& exitCode);

/// Splits "HOST:PORT" ("[::1]:80" for IPv6); false if malformed.
bool parseListenAddress(const std::string& text, std::string& host, std::uint16_t& port);

}  // namespace granular::server
