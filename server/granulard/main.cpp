/// granulard: the daemon (HTTP API, job queue, store). Prints exactly one line on stdout,
/// `listening on HOST:PORT`, once it serves; diagnostics go to stderr.

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <stop_token>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "DaemonConfig.hpp"
#include "common/Log.hpp"
#include "common/TokenFile.hpp"
#include "executors/Executor.hpp"
#include "executors/SlurmExecutor.hpp"
#include "granular/schema/Store.hpp"
#include "http/Api.hpp"
#include "http/HttpServer.hpp"
#include "jobs/JobManager.hpp"
#include "jobs/Sha256.hpp"

#ifndef GRANULAR_ENGINE_VERSION
#define GRANULAR_ENGINE_VERSION "unknown"
#endif
#ifndef GRANULAR_VERSION
#define GRANULAR_VERSION "unknown"
#endif

namespace fs = std::filesystem;
using namespace granular::server;

namespace {

/// Exit code when another granulard holds the data directory's lock (EX_TEMPFAIL).
constexpr int kExitDataDirLocked = 75;

/// Every `period`, folds the store's write-ahead log back into the database and truncates it,
/// until the returned thread is stopped (on destruction).
std::jthread startWalCheckpoints(granular::schema::Store& store, std::chrono::seconds period) {
  return std::jthread([&store, period](std::stop_token stop) {
    std::mutex mutex;
    std::condition_variable_any wake;
    std::unique_lock lock(mutex);
    while (!stop.stop_requested()) {
      wake.wait_for(lock, stop, period, [] { return false; });
      if (stop.stop_requested()) break;
      try {
        if (!store.checkpointWal()) logLine("note: a reader kept part of the WAL; next time");
      } catch (const std::exception& e) {
        logLine(std::string("WAL checkpoint failed: ") + e.what());
      }
    }
  });
}

/// Every `period`, aggregates the results of the studies whose jobs ended since the last pass
/// into the study cache (Api::aggregateEndedStudies), until the returned thread is stopped.
std::jthread startStudyAggregation(const Api& api, std::chrono::milliseconds period) {
  return std::jthread([&api, period](std::stop_token stop) {
    const auto now = [] {
      return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
          .count();
    };
    std::mutex mutex;
    std::condition_variable_any wake;
    std::unique_lock lock(mutex);
    // a pass looks back one period further than the last one started: a job end written
    // while that pass ran is not missed (a study seen twice costs a cache lookup)
    double since = now();
    const double overlap = std::chrono::duration<double>(period).count();
    while (!stop.stop_requested()) {
      wake.wait_for(lock, stop, period, [] { return false; });
      if (stop.stop_requested()) break;
      const double started = now();
      api.aggregateEndedStudies(since - overlap);
      since = started;
    }
  });
}

/// True when `program` is an executable path, or a name found in PATH.
bool findExecutable(const std::string& program) {
  if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t colon = std::min(dirs.find(':', start), dirs.size());
    const std::string dir = dirs.substr(start, colon - start);
    if (!dir.empty() && ::access((fs::path(dir) / program).c_str(), X_OK) == 0) return true;
    start = colon + 1;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  int exitCode = 0;
  const auto config = parseDaemonConfig(argc, argv, exitCode);
  if (!config) return exitCode;
  if (::geteuid() == 0) {
    std::cerr << "granulard: WARNING: running as root. A bug in the daemon, the worker or the "
                 "SQLite query endpoint would then own the machine; run it as an unprivileged "
                 "user (deploy/granulard.service: User=granular)\n";
  }
  if (!isLoopbackHost(config->host) && config->noAuth) {
    std::cerr << "granulard: refusing to listen on " << config->host
              << " (not loopback) with --no-auth; drop --no-auth (the token is then DATA/token) "
                 "or give --token-file\n";
    return 2;
  }
  if (::access(config->worker.c_str(), X_OK) != 0) {
    std::cerr << "granulard: the worker " << config->worker << " is not executable\n";
    return 2;
  }
  const bool haveSlurm = findExecutable(config->slurmSbatch);
  if (config->executor == "slurm" && !haveSlurm) {
    std::cerr << "granulard: --executor slurm, but " << config->slurmSbatch
              << " is not an executable (install slurm-client or set --slurm-sbatch)\n";
    return 2;
  }
  if (!config->slurmTimeLimit.empty() && !isValidSlurmTimeLimit(config->slurmTimeLimit)) {
    std::cerr << "granulard: --slurm-time-limit " << config->slurmTimeLimit
              << " is not a Slurm time (minutes, HH:MM:SS, D-HH:MM:SS)\n";
    return 2;
  }
  if (!config->slurmPartition.empty() && !isValidSlurmPartition(config->slurmPartition)) {
    std::cerr << "granulard: --slurm-partition " << config->slurmPartition
              << " is not a partition name\n";
    return 2;
  }
  ::signal(SIGPIPE, SIG_IGN);
  if (const unsigned cores = std::thread::hardware_concurrency(); config->executor == "local") {
    // allowed (the engine's threads sleep soon at its barriers), but each job runs slower
    const long engineThreads = static_cast<long>(config->jobs) * config->threads;
    if (cores > 0 && engineThreads > static_cast<long>(cores)) {
      logLine("note: --jobs " + std::to_string(config->jobs) + " x --threads " +
              std::to_string(config->threads) + " = " + std::to_string(engineThreads) +
              " engine threads on " + std::to_string(cores) +
              " cores: local jobs will share cores (each runs slower); jobs x threads = cores "
              "is fastest");
    }
  }
  int lockFd = -1;
  try {
    fs::create_directories(config->dataDir / "jobs");
    // one daemon per data directory: an exclusive flock on DATA/lock, held until exit
    const fs::path lockPath = config->dataDir / "lock";
    lockFd = ::open(lockPath.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (lockFd < 0) {
      std::cerr << "granulard: cannot open " << lockPath.string() << ": " << std::strerror(errno)
                << "\n";
      return 1;
    }
    if (::flock(lockFd, LOCK_EX | LOCK_NB) != 0) {
      std::string holder;
      char buf[32] = {};
      if (::pread(lockFd, buf, sizeof buf - 1, 0) > 0) holder = buf;
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      std::cerr << "granulard: the data directory " << config->dataDir.string()
                << " is in use by another granulard"
                << (holder.empty() ? std::string() : " (pid " + holder + ")")
                << "; stop it or choose another --data-dir\n";
      ::close(lockFd);
      return kExitDataDirLocked;
    }
    const std::string pidText = std::to_string(::getpid()) + "\n";
    if (::ftruncate(lockFd, 0) != 0 || ::pwrite(lockFd, pidText.data(), pidText.size(), 0) < 0) {
      logLine("note: cannot write the pid into " + lockPath.string());
    }
    std::string token = config->token;
    if (config->noAuth) {
      logLine(
          "WARNING: --no-auth: no token is asked for. Every process on this machine, of "
          "every user, may submit, cancel and delete jobs and run queries; drop --no-auth "
          "to use DATA/token");
    } else if (token.empty()) {
      bool created = false;
      token = loadOrCreateToken(config->dataDir, created);
      logLine(std::string(created ? "created a new bearer token in " : "bearer token from ") +
              (config->dataDir / "token").string() +
              " (granctl and the Python client read it there: --data-dir or GRANULAR_DATA_DIR)");
    } else if (struct stat st{}; ::stat(config->tokenFile.c_str(), &st) == 0 &&
                                 (st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
      logLine("note: --token-file " + config->tokenFile.string() +
              " is open to group or others; chmod 600 it");
    }
    granular::schema::Store store((config->dataDir / "granular.sqlite").string(),
                                  static_cast<std::size_t>(config->httpThreads) + 4);
    Metrics metrics;
    LocalExecutor executor(config->workerNice);
    JobManagerConfig jobConfig;
    jobConfig.dataDir = fs::absolute(config->dataDir);
    jobConfig.worker = fs::absolute(config->worker);
    jobConfig.maxConcurrent = config->jobs;
    jobConfig.maxAttempts = config->maxAttempts;
    jobConfig.checkpointEverySeconds = config->checkpointEverySeconds;
    jobConfig.keepBulkFiles = config->keepFiles;
    jobConfig.minFreeBytes = config->minFreeBytes;
    // the spare file, deleted to record job ends on a full disk: half the reserve, 4 MiB at most
    jobConfig.spareBytes =
        std::min<std::uint64_t>(std::uint64_t{4} << 20, config->minFreeBytes / 2);
    jobConfig.defaultExecutor = config->executor;
    std::unique_ptr<SlurmExecutor> slurm;  // declared before the manager, which uses it
    JobManager jobs(store, executor, metrics, jobConfig);

    std::vector<std::string> executors = {"local"};
    if (haveSlurm) {
      SlurmSettings settings;
      settings.sbatch = config->slurmSbatch;
      settings.squeue = config->slurmSqueue;
      settings.scancel = config->slurmScancel;
      settings.slurmConf = config->slurmConf.empty() ? fs::path() : fs::absolute(config->slurmConf);
      settings.pollSeconds = config->slurmPollInterval;
      settings.extraSbatchArguments = config->slurmSbatchArgs;
      // default tag: the data directory's, so that two daemons never adopt each other's jobs
      const std::string dataDirHash = sha256Hex(fs::weakly_canonical(jobConfig.dataDir).string());
      settings.tag = !config->slurmTag.empty() ? config->slurmTag : dataDirHash.substr(0, 12);
      slurm = std::make_unique<SlurmExecutor>(settings);
      ExecutorSlot slot;
      slot.executor = slurm.get();
      slot.jobRoot = config->slurmJobRoot.empty() ? jobConfig.dataDir / "jobs"
                                                  : fs::absolute(config->slurmJobRoot);
      fs::create_directories(slot.jobRoot);
      slot.maxConcurrent = config->slurmMaxJobs;
      slot.defaults.partition = config->slurmPartition;
      slot.defaults.timeLimit = config->slurmTimeLimit;
      slot.defaults.cpus = config->slurmCpusPerJob;
      jobs.addExecutor(slot);
      executors.push_back("slurm");
      std::string extra;
      for (const auto& a : settings.extraSbatchArguments) extra += " " + a;
      logLine("Slurm executor: " + settings.sbatch + extra + ", jobs in " + slot.jobRoot.string() +
              ", tag " + settings.tag + (config->executor == "slurm" ? " (the default)" : ""));
    }

    ApiConfig apiConfig;
    apiConfig.token = token;
    apiConfig.access.listenHost = config->host;
    apiConfig.access.listenPort = config->port;
    apiConfig.access.allowedHosts = config->allowedHosts;
    apiConfig.access.quota.maxThreadsPerJob = config->maxThreadsPerJob;
    apiConfig.access.quota.maxQueuedParticleSteps = config->maxQueuedParticleSteps;
    apiConfig.webRoot = fs::absolute(config->webRoot);
    apiConfig.jobRoots = {jobConfig.dataDir / "jobs"};
    if (slurm && !config->slurmJobRoot.empty()) {
      apiConfig.jobRoots.push_back(fs::absolute(config->slurmJobRoot));
    }
    apiConfig.planner.engineVersion = GRANULAR_ENGINE_VERSION;
    apiConfig.planner.defaultThreads = config->threads;
    apiConfig.planner.executors = executors;
    apiConfig.planner.worker = jobConfig.worker;
    apiConfig.query.maxSeconds = config->queryTimeoutSeconds;
    apiConfig.query.maxRows = config->queryMaxRows;
    // a query holds its HTTP thread while it waits: keep at least one thread for the rest
    granular::schema::QueryPoolConfig queryPool;
    queryPool.workers = std::max(1, config->httpThreads / 2);
    queryPool.maxQueued = std::max(0, config->httpThreads - 1 - queryPool.workers);
    store.configureQueries(queryPool);
    apiConfig.version = GRANULAR_VERSION;
    Api api(store, jobs, metrics, apiConfig);

    HttpServerConfig httpConfig;
    httpConfig.threads = config->httpThreads;
    httpConfig.maxBodyBytes = config->maxBodyBytes;
    HttpServer server(api, metrics, httpConfig);
    std::string bound;
    if (const auto ec = server.listen(config->host, config->port, bound)) {
      std::cerr << "granulard: cannot listen on " << config->host << ":" << config->port << ": "
                << ec.message() << "\n";
      return 1;
    }
    std::string boundHost;
    std::uint16_t boundPort = 0;
    if (parseListenAddress(bound, boundHost, boundPort)) {
      api.setListenAddress(config->host, boundPort);
    }
    jobs.start();
    const std::jthread checkpoints = startWalCheckpoints(store, std::chrono::seconds(60));
    const std::jthread aggregation = startStudyAggregation(api, std::chrono::seconds(1));
    std::printf("listening on %s\n", bound.c_str());
    std::fflush(stdout);
    const int signalNumber = server.run();
    logLine("signal " + std::to_string(signalNumber) +
            ": stopping; local jobs checkpoint and go back to the queue, Slurm jobs go on");
    jobs.shutdown();
    logLine("stopped");
  } catch (const TokenFileError& e) {
    std::cerr << "granulard: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "granulard: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
