/// granulard: the daemon of DESIGN §4-5. Prints exactly one line on stdout,
/// `listening on HOST:PORT`, once it serves; diagnostics go to stderr.

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "DaemonConfig.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/Store.hpp"
#include "http/Api.hpp"
#include "http/HttpServer.hpp"
#include "jobs/JobManager.hpp"
#include "jobs/Log.hpp"

#ifndef GRANULAR_ENGINE_VERSION
#define GRANULAR_ENGINE_VERSION "unknown"
#endif
#ifndef GRANULAR_VERSION
#define GRANULAR_VERSION "unknown"
#endif

namespace fs = std::filesystem;
using namespace granular::server;

int main(int argc, char** argv) {
  int exitCode = 0;
  const auto config = parseDaemonConfig(argc, argv, exitCode);
  if (!config) return exitCode;
  if (!isLoopbackHost(config->host) && config->token.empty()) {
    std::cerr << "granulard: refusing to listen on " << config->host
              << " (not loopback) without --token-file\n";
    return 2;
  }
  if (::access(config->worker.c_str(), X_OK) != 0) {
    std::cerr << "granulard: the worker " << config->worker << " is not executable\n";
    return 2;
  }
  ::signal(SIGPIPE, SIG_IGN);
  try {
    fs::create_directories(config->dataDir / "jobs");
    granular::schema::Store store((config->dataDir / "granular.sqlite").string(),
                                  static_cast<std::size_t>(config->httpThreads) + 4);
    Metrics metrics;
    LocalExecutor executor;
    JobManagerConfig jobConfig;
    jobConfig.dataDir = fs::absolute(config->dataDir);
    jobConfig.worker = fs::absolute(config->worker);
    jobConfig.maxConcurrent = config->jobs;
    jobConfig.maxAttempts = config->maxAttempts;
    jobConfig.checkpointEverySeconds = config->checkpointEverySeconds;
    jobConfig.keepBulkFiles = config->keepFiles;
    JobManager jobs(store, executor, metrics, jobConfig);

    ApiConfig apiConfig;
    apiConfig.token = config->token;
    apiConfig.planner.engineVersion = GRANULAR_ENGINE_VERSION;
    apiConfig.planner.defaultThreads = config->threads;
    apiConfig.query.maxSeconds = config->queryTimeoutSeconds;
    apiConfig.query.maxRows = config->queryMaxRows;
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
    jobs.start();
    std::printf("listening on %s\n", bound.c_str());
    std::fflush(stdout);
    const int signalNumber = server.run();
    logLine("signal " + std::to_string(signalNumber) +
            ": stopping; running jobs checkpoint and go back to the queue");
    jobs.shutdown();
    logLine("stopped");
  } catch (const std::exception& e) {
    std::cerr << "granulard: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
