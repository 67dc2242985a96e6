#include "DaemonConfig.hpp"

#include "common/DiskSpace.hpp"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <fstream>
#include <iostream>
#include <sstream>

#ifndef GRANULAR_VERSION
#define GRANULAR_VERSION "unknown"
#endif

namespace granular::server {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxJobs = 256;
constexpr int kMaxHttpThreads = 64;

fs::path defaultWorker() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "granular-worker";
  for (const fs::path& candidate : {self.parent_path() / "granular-worker",
                                    self.parent_path() / "worker" / "granular-worker"}) {
    if (fs::exists(candidate)) return candidate;
  }
  return self.parent_path() / "granular-worker";
}

/// The dashboard's files: web/ next to granulard (the build tree) if it has an index.html, else
/// ../share/granular/web (an installed tree), else web/ next to granulard (then / is a 404).
fs::path defaultWebRoot() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "web";
  const fs::path installed = self.parent_path().parent_path() / "share" / "granular" / "web";
  for (const fs::path& candidate : {self.parent_path() / "web", installed}) {
    if (fs::exists(candidate / "index.html")) return candidate;
  }
  return self.parent_path() / "web";
}

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return {};
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

}  // namespace

bool parseListenAddress(const std::string& text, std::string& host, std::uint16_t& port) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) return false;
  host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  const std::string portText = text.substr(colon + 1);
  unsigned value = 0;
  const auto r = std::from_chars(portText.data(), portText.data() + portText.size(), value);
  if (r.ec != std::errc() || r.ptr != portText.data() + portText.size() || value > 65535) {
    return false;
  }
  port = static_cast<std::uint16_t>(value);
  return !host.empty();
}

std::optional<DaemonConfig> parseDaemonConfig(int argc, char** argv, int& exitCode) {
  DaemonConfig config;
  CLI::App app{"granulard: queues granular packing jobs, runs them, stores and serves results"};
  app.set_config("--config", "", "config file (TOML or INI; keys are the long flag names)");
  // a key that names no flag is a typo, not something to ignore
  app.allow_config_extras(CLI::config_extras_mode::error);
  app.set_version_flag("--version", std::string("granulard ") + GRANULAR_VERSION);
  std::string listen = "127.0.0.1:8470";
  std::string dataDir = config.dataDir.string();
  std::string tokenFile;
  std::string worker;
  app.add_option("--listen", listen, "HOST:PORT to serve on; port 0 picks a free one")
      ->capture_default_str();
  app.add_option("--data-dir", dataDir,
                 "directory of the database, the job directories and the token (env " +
                     std::string(kDataDirEnv) + ")")
      ->envname(kDataDirEnv)
      ->capture_default_str();
  app.add_option("--jobs", config.jobs, "worker processes at once")
      ->check(CLI::Range(1, kMaxJobs))
      ->capture_default_str();
  app.add_option("--threads", config.threads, "engine threads per job (unless its spec says)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  auto* tokenOption = app.add_option(
      "--token-file", tokenFile,
      "file holding the bearer token clients must send (default: DATA/token, created with a "
      "random token on the first start)");
  app.add_flag("--no-auth", config.noAuth,
               "serve without any token (loopback only): every local process may submit, cancel "
               "and delete")
      ->excludes(tokenOption);
  app.add_option("--allowed-host", config.allowedHosts,
                 "a name (NAME or NAME:PORT) the Host header may carry besides the listen address "
                 "and localhost (repeatable; e.g. behind a reverse proxy)");
  app.add_option("--max-threads-per-job", config.maxThreadsPerJob,
                 "quota: the largest `threads` a job may ask (429 quota_exceeded above)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--max-queued-particle-steps", config.maxQueuedParticleSteps,
                 "quota: the largest sum of n x settle.max_time / dt over the queued and running "
                 "jobs (429 quota_exceeded above)")
      ->check(CLI::Range(1.0, 1e18))
      ->capture_default_str();
  app.add_option("--worker", worker, "granular-worker executable (default: next to granulard)");
  app.add_option("--max-attempts", config.maxAttempts, "worker starts before a crashing job fails")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--checkpoint-every", config.checkpointEverySeconds,
                 "seconds between worker checkpoints")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  app.add_option("--http-threads", config.httpThreads, "threads serving HTTP")
      ->check(CLI::Range(1, kMaxHttpThreads))
      ->capture_default_str();
  app.add_option("--max-body-bytes", config.maxBodyBytes, "largest accepted request body")
      ->check(CLI::Range(std::size_t{1024}, std::size_t{1} << 30))
      ->capture_default_str();
  app.add_option("--query-timeout", config.queryTimeoutSeconds, "time limit of /v1/query [s]")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  app.add_option("--query-max-rows", config.queryMaxRows, "row limit of /v1/query")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--worker-nice", config.workerNice,
                 "how much nicer than the daemon the workers run (added to its niceness)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  app.add_flag("--keep-files", config.keepFiles,
               "keep the CSV tables and checkpoint of a job after ingesting them");
  std::string minFreeSpace = "256M";
  app.add_option("--min-free-space", minFreeSpace,
                 "no job starts while the data directory has less free space (bytes, or with "
                 "a suffix k, M, G, T: powers of 1024; 0: no reserve)")
      ->check([](const std::string& text) {
        try {
          parseByteSize(text);
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      })
      ->capture_default_str();
  std::string webRoot;
  app.add_option("--web-root", webRoot,
                 "directory of the dashboard's files (default: web/ next to granulard, else "
                 "../share/granular/web)");
  std::string slurmConf;
  std::string slurmJobRoot;
  app.add_option("--executor", config.executor, "executor of studies that name none")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  app.add_option("--slurm-sbatch", config.slurmSbatch, "sbatch executable")->capture_default_str();
  app.add_option("--slurm-squeue", config.slurmSqueue, "squeue executable")->capture_default_str();
  app.add_option("--slurm-scancel", config.slurmScancel, "scancel executable")
      ->capture_default_str();
  app.add_option("--slurm-conf", slurmConf, "SLURM_CONF for the Slurm commands (default: inherit)");
  app.add_option("--slurm-job-root", slurmJobRoot,
                 "job directories of Slurm jobs, on storage every node sees (default: DATA/jobs)");
  app.add_option("--slurm-partition", config.slurmPartition,
                 "partition of jobs whose study names none (default: the cluster's)");
  app.add_option("--slurm-time-limit", config.slurmTimeLimit,
                 "time limit of jobs whose study names none, e.g. 2:00:00 "
                 "(default: the cluster's)");
  app.add_option("--slurm-cpus-per-job", config.slurmCpusPerJob,
                 "cores per Slurm job (default 0: the job's engine threads)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--slurm-poll-interval", config.slurmPollInterval,
                 "seconds between two squeue --json calls")
      ->check(CLI::Range(0.2, 3600.0))
      ->capture_default_str();
  app.add_option("--slurm-max-jobs", config.slurmMaxJobs, "jobs handed to Slurm at once")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--slurm-sbatch-arg", config.slurmSbatchArgs,
                 "extra sbatch argument (repeatable), e.g. --slurm-sbatch-arg=--account=physics");
  app.add_option("--slurm-tag", config.slurmTag,
                 "tag in the comment of this daemon's Slurm jobs (default: from --data-dir)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ConfigError& e) {
    std::cerr << "granulard: --config: " << e.what() << "\n";
    exitCode = 2;
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    exitCode = app.exit(e) == 0 ? 0 : 2;
    return std::nullopt;
  }
  if (!parseListenAddress(listen, config.host, config.port)) {
    std::cerr << "granulard: --listen " << listen << " is not HOST:PORT\n";
    exitCode = 2;
    return std::nullopt;
  }
  config.dataDir = dataDir;
  config.minFreeBytes = parseByteSize(minFreeSpace);
  for (const std::string& name : config.allowedHosts) {
    const bool bad = name.empty() || name.find_first_of("/@ \t\r\n,") != std::string::npos;
    if (bad) {
      std::cerr << "granulard: --allowed-host '" << name << "' is not NAME or NAME:PORT\n";
      exitCode = 2;
      return std::nullopt;
    }
  }
  if (config.threads > config.maxThreadsPerJob) {
    std::cerr << "granulard: --threads " << config.threads << " exceeds --max-threads-per-job "
              << config.maxThreadsPerJob << "\n";
    exitCode = 2;
    return std::nullopt;
  }
  config.slurmConf = slurmConf;
  config.slurmJobRoot = slurmJobRoot;
  config.webRoot = webRoot.empty() ? defaultWebRoot() : fs::path(webRoot);
  config.worker = worker.empty() ? defaultWorker() : fs::path(worker);
  if (!tokenFile.empty()) {
    config.tokenFile = tokenFile;
    std::ifstream in(tokenFile);
    std::stringstream text;
    text << in.rdbuf();
    config.token = trim(text.str());
    if (!in || config.token.empty()) {
      std::cerr << "granulard: --token-file " << tokenFile << " is unreadable or empty\n";
      exitCode = 2;
      return std::nullopt;
    }
  }
  return config;
}

}  // namespace granular::server
