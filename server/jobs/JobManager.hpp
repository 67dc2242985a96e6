#pragma once
/// The job queue and its runners: picks queued jobs fairly (Store::nextQueued), runs each in its
/// own worker process in DATA/jobs/<id>/, follows its progress lines, ingests its result,
/// retries crashed workers, cancels on request and checkpoints everything on shutdown.

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "executors/Executor.hpp"
#include "granular/schema/Store.hpp"
#include "http/Metrics.hpp"

namespace granular::server {

/// Settings of the job manager.
struct JobManagerConfig {
  std::filesystem::path dataDir;            ///< jobs live in dataDir/jobs/<id>/
  std::filesystem::path worker;             ///< the granular-worker executable
  int maxConcurrent = 1;                    ///< worker processes at once (--jobs)
  int maxAttempts = 3;                      ///< worker starts before a crashing job fails
  double checkpointEverySeconds = 5.0;      ///< passed to the worker
  double progressWriteSeconds = 0.5;        ///< least interval between progress writes
  double shutdownGraceSeconds = 30.0;       ///< SIGTERMed workers get this long to checkpoint
  double orphanWaitSeconds = 20.0;          ///< a previous daemon's worker gets this to exit
  bool keepBulkFiles = false;               ///< keep the CSVs and checkpoint after ingest
};

/// Outcome of a cancel request.
enum class CancelOutcome { Cancelled, NotFound, AlreadyFinished };

/// Runs the queue. Thread-safe.
class JobManager {
 public:
  JobManager(schema::Store& store, Executor& executor, Metrics& metrics, JobManagerConfig config);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  /// Requeues jobs a previous daemon left running (they resume from their checkpoints) and
  /// starts the scheduler.
  void start();
  /// Wakes the scheduler (new jobs were queued).
  void wake();
  /// Cancels a queued or running job; a running worker is killed (SIGKILL) at once.
  CancelOutcome cancel(const std::string& jobId);
  /// Graceful stop: no new workers; running ones get SIGTERM, checkpoint and go back to queued.
  void shutdown();
  /// Workers running now.
  std::size_t runningCount() const;

 private:
  struct Active {
    std::string jobId;
    std::unique_ptr<Execution> execution;  ///< null until started
    bool cancelled = false;
    bool finished = false;
    std::thread thread;
  };

  void schedulerLoop();
  void runJob(std::shared_ptr<Active> active, schema::JobRecord job);
  void finishRun(Active& active, const schema::JobRecord& job, const std::filesystem::path& dir,
                 const ExitStatus& status);
  void handleCrash(const schema::JobRecord& job, const std::string& reason,
                   const std::filesystem::path& dir);
  void ingest(const schema::JobRecord& job, const std::filesystem::path& dir);
  bool waitForLock(const std::filesystem::path& lockFile);
  void reapFinished();

  schema::Store& m_store;
  Executor& m_executor;
  Metrics& m_metrics;
  JobManagerConfig m_config;

  mutable std::mutex m_mutex;
  std::condition_variable m_changed;
  std::map<std::string, std::shared_ptr<Active>> m_active;
  bool m_stopping = false;
  bool m_wake = false;
  std::thread m_scheduler;
};

/// Tail of a text file (for error reports), at most `maxBytes`.
std::string fileTail(const std::filesystem::path& path, std::size_t maxBytes);

}  // namespace granular::server
