#pragma once
/// The job queue and its runners: picks queued jobs fairly (Store::nextQueued), runs each in its
/// own worker process (through the executor the job asks for: local or Slurm) in a job
/// directory cleared of any earlier attempt, follows its progress lines, ingests its result,
/// retries crashed workers, cancels on request, checkpoints local workers on shutdown and adopts
/// Slurm jobs after a restart. A state change the store refuses is retried with backoff and,
/// failing that, by the reaper, which also ends jobs left `running` without a worker; no job
/// starts while its file system has less than the reserve free.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/Metrics.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// Settings of the job manager.
struct JobManagerConfig {
  std::filesystem::path dataDir;        ///< jobs live in dataDir/jobs/<id>/
  std::filesystem::path worker;         ///< the granular-worker executable
  int maxConcurrent = 1;                ///< worker processes at once (--jobs)
  int maxAttempts = 3;                  ///< worker starts before a crashing job fails
  double checkpointEverySeconds = 5.0;  ///< passed to the worker
  double progressWriteSeconds = 0.5;    ///< least interval between progress writes
  double shutdownGraceSeconds = 30.0;   ///< SIGTERMed workers get this long to checkpoint
  double orphanWaitSeconds = 20.0;      ///< a previous daemon's worker gets this to exit
  bool keepBulkFiles = false;           ///< keep the CSVs and checkpoint after ingest
  /// No job starts while its job directory's file system has less free than this [bytes].
  std::uint64_t minFreeBytes = 0;
  /// Size of DATA/spare-space, a file the manager deletes to record a job's end when the disk is
  /// full (and writes again once there is room); 0: none [bytes].
  std::uint64_t spareBytes = 0;
  /// A store write that fails is retried (backoff from 50 ms, doubling to 2 s) this long before
  /// the runner leaves it to the reaper [s].
  double storeRetrySeconds = 10.0;
  /// The reaper's period: it writes the job ends the runners could not, and requeues or fails
  /// jobs left `running` without a worker [s].
  double reapEverySeconds = 5.0;
  /// The executor of jobs whose study names none; empty: the constructor's executor.
  std::string defaultExecutor;
};

/// Where an executor's jobs live and how many it runs at once.
struct ExecutorSlot {
  Executor* executor = nullptr;
  std::filesystem::path jobRoot;  ///< job directories are jobRoot/<id>/
  int maxConcurrent = 1;
  /// Defaults of the jobs' resource requests (the study's "executor" block overrides them);
  /// cpus 0: the job's engine threads.
  ResourceRequest defaults{.partition = {}, .timeLimit = {}, .cpus = 0};
};

/// Outcome of a cancel request.
enum class CancelOutcome { Cancelled, NotFound, AlreadyFinished };

/// Runs the queue. Thread-safe.
class JobManager {
 public:
  /// `executor` runs at most config.maxConcurrent jobs in config.dataDir/jobs.
  JobManager(schema::Store& store, Executor& executor, Metrics& metrics, JobManagerConfig config);
  ~JobManager();
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  /// Adds another executor (before start()); jobs whose study names it run there.
  void addExecutor(const ExecutorSlot& slot);
  /// Adopts the jobs a previous daemon left running on an executor that outlives it (Slurm),
  /// requeues the others (they resume from their checkpoints) and starts the scheduler.
  void start();
  /// Wakes the scheduler (new jobs were queued).
  void wake();
  /// Cancels a queued or running job; a running worker is killed (SIGKILL, scancel) at once.
  CancelOutcome cancel(const std::string& jobId);
  /// Graceful stop: no new workers; running local ones get SIGTERM, checkpoint and go back to
  /// queued; Slurm jobs go on running and stay `running`, for the next daemon to adopt.
  void shutdown();
  /// Workers running now.
  std::size_t runningCount() const;
  /// Why queued jobs are not starting now (too little free space), empty when nothing holds them.
  std::string queueHeldReason() const;

 private:
  struct Active {
    std::string jobId;
    const ExecutorSlot* slot = nullptr;
    std::unique_ptr<Execution> execution;  ///< null until started
    bool adopt = false;                    ///< follow the previous daemon's worker
    bool cancelled = false;
    bool finished = false;
    std::thread thread;
  };

  void schedulerLoop();
  void pollLoop();
  const ExecutorSlot* slotFor(const schema::JobRecord& job) const;
  LaunchSpec launchSpec(const schema::JobRecord& job, const ExecutorSlot& slot) const;
  /// The job's thread: adopts a worker that outlived the previous daemon, or prepares the job
  /// directory and starts one; then follows it to its end.
  void runJob(std::shared_ptr<Active> active, schema::JobRecord job);
  /// Takes over a worker the previous daemon left running (Slurm), or requeues the job.
  void adoptJob(Active& active, const schema::JobRecord& job, const LaunchSpec& launch,
                const std::filesystem::path& dir);
  /// Waits for a previous worker's lock, ingests a result finished meanwhile, or writes
  /// spec.json and analysis.json and starts the worker.
  void prepareAndStartJob(Active& active, const schema::JobRecord& job, const LaunchSpec& launch,
                          const std::filesystem::path& dir);
  /// Starts the worker on the job's executor (unless stopping or cancelled) and follows it.
  void startWorker(Active& active, const schema::JobRecord& job, const LaunchSpec& launch,
                   const std::filesystem::path& dir);
  void follow(Active& active, const schema::JobRecord& job, const std::filesystem::path& dir,
              Execution& execution);
  void finishRun(Active& active, const schema::JobRecord& job, const std::filesystem::path& dir,
                 const ExitStatus& status);
  void handleCrash(const schema::JobRecord& job, const std::string& reason,
                   const std::filesystem::path& dir);
  /// Ingests the job directory; the job's end is recorded durably (record()).
  void ingest(const schema::JobRecord& job, const std::filesystem::path& dir);
  /// One ingest; throws when the store refused it, so that it is tried again.
  void ingestOnce(const schema::JobRecord& job, const std::filesystem::path& dir);
  bool waitForLock(const std::filesystem::path& lockFile);
  void reapFinished();
  /// Moves the previous attempt's result.json, logs and status into attempt-N/ (the newest
  /// kKeptAttempts are kept) and removes its tables and plots, so that no stale result is read.
  void setAsidePreviousAttempt(const schema::JobRecord& job, const std::filesystem::path& dir);
  /// Runs the store write `write` until it succeeds, with backoff, for at most
  /// storeRetrySeconds (every failure logged; a full disk frees the spare file first). False
  /// when it still fails or the manager stops.
  bool durably(const std::string& jobId, const std::string& what,
               const std::function<void()>& write);
  /// durably(), and when that fails, leaves the write to the reaper.
  void record(const std::string& jobId, const std::string& what, std::function<void()> write);
  /// The store write of a best-effort update (progress, the worker's pid): one try, logged.
  bool tryWrite(const std::string& jobId, const std::string& what,
                const std::function<void()>& write);
  /// The reaper (on the scheduler's thread, every reapEverySeconds): retries the unrecorded job
  /// ends, ends running jobs that have no runner (requeued, or failed after maxAttempts), kills
  /// what holds a dead local worker's output open, and keeps the spare file.
  void reap();
  /// Of the slots with room, those whose job root has at least minFreeBytes free.
  std::vector<std::string> slotsWithSpace(const std::vector<const ExecutorSlot*>& slots);
  void ensureSpare();
  bool releaseSpare();

  schema::Store& m_store;
  Metrics& m_metrics;
  JobManagerConfig m_config;
  std::vector<std::unique_ptr<ExecutorSlot>> m_slots;  ///< the first one is the constructor's
  std::string m_defaultExecutor;

  mutable std::mutex m_mutex;
  std::condition_variable m_changed;
  std::map<std::string, std::shared_ptr<Active>> m_active;
  /// A job end the store refused even after durably(): retried by the reaper.
  struct Unrecorded {
    std::string what;
    std::function<void()> write;
    std::chrono::steady_clock::time_point lastLog;
  };
  std::map<std::string, Unrecorded> m_unrecorded;
  /// Jobs requeued from `running` without a recorded end (daemon start, reaper): a result.json
  /// in their directory is the one of that run, ingested instead of starting again.
  std::set<std::string> m_recovered;
  std::string m_heldReason;
  bool m_stopping = false;
  bool m_wake = false;
  std::thread m_scheduler;
  std::thread m_poller;
};

/// Tail of a text file (for error reports), at most `maxBytes`.
std::string fileTail(const std::filesystem::path& path, std::size_t maxBytes);

}  // namespace granular::server
