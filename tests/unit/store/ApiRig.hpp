#pragma once
/// The API over a store in a temporary directory, for the handler tests without sockets: no
/// job ever starts (the job manager's worker does not exist), while the planner asks the real
/// worker (GRANULAR_TEST_WORKER) for the engine's checks of a submission.

#include <filesystem>

#include "common/Metrics.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/Store.hpp"
#include "http/Api.hpp"
#include "jobs/JobManager.hpp"

namespace granular::server {

struct ApiRig {
  explicit ApiRig(const std::filesystem::path& dir, std::string engineVersion = "test")
      : store((dir / "db.sqlite").string()),
        jobs(store, executor, metrics, jobConfigIn(dir)),
        api(store, jobs, metrics, apiConfig(std::move(engineVersion))) {}
  static JobManagerConfig jobConfigIn(const std::filesystem::path& dir) {
    JobManagerConfig c;
    c.dataDir = dir;
    c.worker = "/nonexistent";
    return c;
  }
  static ApiConfig apiConfig(std::string engineVersion) {
    ApiConfig c;
    c.planner.engineVersion = std::move(engineVersion);
    c.planner.defaultThreads = 1;
    c.planner.worker = GRANULAR_TEST_WORKER;
    return c;
  }
  schema::Store store;
  Metrics metrics;
  LocalExecutor executor;
  JobManager jobs;
  Api api;
};

}  // namespace granular::server
