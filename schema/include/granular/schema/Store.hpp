#pragma once
/// The SQLite store: studies, jobs, results, statistics, particles, contacts and
/// plots in one database. WAL, foreign keys, a busy timeout, prepared statements with bound
/// parameters only, RAII transactions; one writer connection and a pool of readers.
/// Migrations (schema/sql/NNNN_*.sql) are applied on open, forward only.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/schema/Packing.hpp"

namespace granular::schema {

namespace detail {
class Database;
class Statement;
}  // namespace detail

/// A failed SQLite call: the SQLite (extended) result code, the errno of the system call that
/// failed (0 when none did) and a message naming the call.
class StoreError : public std::runtime_error {
 public:
  StoreError(int code, const std::string& message, int systemError = 0)
      : std::runtime_error(message), m_code(code), m_systemError(systemError) {}
  int code() const noexcept { return m_code; }
  int systemError() const noexcept { return m_systemError; }
  /// True when the database could not grow: SQLITE_FULL, or a system call that failed with
  /// ENOSPC or EDQUOT.
  bool diskFull() const noexcept;

 private:
  int m_code;
  int m_systemError;
};

/// Job lifecycle: queued → running → succeeded | failed | cancelled.
enum class JobState { Queued, Running, Succeeded, Failed, Cancelled };

/// "queued", "running", ...
const char* jobStateName(JobState state);
/// Parses a state name; false on anything else.
bool parseJobState(const std::string& name, JobState& out);
/// True for succeeded, failed and cancelled.
bool isTerminal(JobState state);

/// One row of `jobs`. Times are Unix seconds; unset ones are nullopt.
struct JobRecord {
  std::int64_t key = 0;  ///< internal integer key (foreign key of the bulk tables)
  std::string id;        ///< public id (prefix of the hash)
  std::string hash;      ///< SHA-256 of canonical params + engine version + analysis
  std::string params;    ///< canonical JSON of the job's parameters
  std::string analysis;  ///< canonical JSON of the analysis config ("{}" by default)
  std::string engineVersion;
  std::int64_t seed = 0;
  JobState state = JobState::Queued;
  int attempts = 0;  ///< worker starts that ended abnormally (crash, signal)
  std::int64_t step = 0;
  std::int64_t stepsMax = 0;
  double progress = 0.0;  ///< fraction 0..1
  std::optional<double> kineticEnergy;
  std::optional<double> particleStepsPerSecond;
  double createdAt = 0.0;
  std::optional<double> startedAt;
  std::optional<double> finishedAt;
  std::string error;                      ///< JSON object, empty when none
  std::string executor;                   ///< the executor that runs (or ran) it: "local", "slurm"
  std::optional<std::int64_t> workerPid;  ///< local workers only
  /// The study's "executor" block as canonical JSON; empty: the daemon's default executor.
  std::string executorRequest;
  std::optional<std::int64_t> slurmJobId;  ///< the Slurm job of its current or last run
};

/// One row of `studies`.
struct StudyRecord {
  std::int64_t key = 0;
  std::string id;
  std::string name;
  std::string spec;  ///< the submitted study spec, as canonical JSON
  double createdAt = 0.0;
};

/// A job as a member of a study: its position in the sweep and the swept values (JSON object).
struct StudyMember {
  std::string jobId;
  int position = 0;
  std::string sweep;
};

/// A job to create if no job with the same hash exists yet.
struct NewJob {
  std::string id;
  std::string hash;
  std::string params;
  std::string analysis;
  std::string engineVersion;
  std::int64_t seed = 0;
  std::string sweep;  ///< swept values of this job within its study (JSON object)
  /// The study's "executor" block (canonical JSON), empty for the daemon's default. A job that
  /// already exists keeps its request unless it is queued again (failed or cancelled before).
  std::string executorRequest;
};

/// What insertStudy did.
struct StudyInsertOutcome {
  bool studyCreated = false;
  int newJobs = 0;
  int reusedJobs = 0;
  int requeuedJobs = 0;  ///< reused jobs that had failed or been cancelled, queued again
};

/// What deleteStudy did.
struct StudyDeleteOutcome {
  std::vector<std::string> deletedJobs;  ///< jobs no other study used
  std::vector<std::string> keptJobs;     ///< jobs another study still uses
};

/// Filter of listJobs; empty fields match everything.
struct JobFilter {
  std::optional<JobState> state;
  std::optional<std::string> studyId;
  int limit = 1000;
};

/// Progress reported by a worker.
struct JobProgress {
  std::int64_t step = 0;
  std::int64_t stepsMax = 0;
  double fraction = 0.0;
  std::optional<double> kineticEnergy;
  std::optional<double> particleStepsPerSecond;
};

/// The stored non-bulk parts of a job's result (served with GET /v1/jobs/{id}/results), each a JSON
/// text.
struct StoredResult {
  std::string state;
  std::string params;
  std::string packing;
  std::string run;
  std::string warnings;                                         ///< JSON array of strings
  std::vector<std::pair<std::string, std::string>> statistics;  ///< name → JSON, by name
};

/// Limits of the read-only SQL endpoint.
struct QueryLimits {
  int maxRows = 10000;
  double maxSeconds = 2.0;  ///< wall clock from submission (time in the queue included)
  std::size_t maxSqlBytes = 8192;
  std::size_t maxResultBytes = std::size_t{32} << 20;  ///< JSON text of the rows
};

/// The pool that runs read-only queries (Store::configureQueries): `workers` threads, each with
/// its own connection, and at most `maxQueued` queries waiting for one. A caller waits on its
/// own thread, so workers + maxQueued is the most threads that queries can hold at once.
struct QueryPoolConfig {
  int workers = 2;
  int maxQueued = 2;
};

/// The outcome of a read-only query: either columns and rows (as JSON text of an array of
/// arrays) or an error (code: "invalid_sql", "forbidden_sql", "query_timeout",
/// "result_too_large", "query_busy").
struct QueryOutcome {
  std::vector<std::string> columns;
  std::string rowsJson;  ///< "[[...],[...]]"
  int rowCount = 0;
  bool truncated = false;
  std::string errorCode;
  std::string errorMessage;
  bool ok() const { return errorCode.empty(); }
};

class Store;

/// Writes one job's result in one transaction; rolls back unless commit() is called.
/// Obtain from Store::beginIngest; holds the store's writer for its lifetime.
class ResultIngest {
 public:
  ~ResultIngest();
  ResultIngest(const ResultIngest&) = delete;
  ResultIngest& operator=(const ResultIngest&) = delete;

  void addParticle(const Particle& particle);
  void addContact(const Contact& contact);
  void addStatistic(const std::string& name, const std::string& json);
  void addPlot(const std::string& name, const std::string& svg);
  /// Stores the summary blocks and the warnings (a JSON array of strings), marks the job
  /// succeeded and commits. Returns false (and rolls back) if the job is no longer running,
  /// e.g. it was cancelled meanwhile.
  bool commit(const std::string& state, const std::string& params, const std::string& packing,
              const std::string& run, const std::string& warnings = "[]");

 private:
  friend class Store;
  struct Impl;
  explicit ResultIngest(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

/// Reads a job's contacts in order without loading them all (owns a read connection).
class ContactCursor {
 public:
  ~ContactCursor();
  ContactCursor(const ContactCursor&) = delete;
  ContactCursor& operator=(const ContactCursor&) = delete;
  /// Fills `out` with the next contact; false at the end.
  bool next(Contact& out);

 private:
  friend class Store;
  struct Impl;
  explicit ContactCursor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

/// Reads a job's particles in id order without loading them all.
class ParticleCursor {
 public:
  ~ParticleCursor();
  ParticleCursor(const ParticleCursor&) = delete;
  ParticleCursor& operator=(const ParticleCursor&) = delete;
  bool next(Particle& out);

 private:
  friend class Store;
  struct Impl;
  explicit ParticleCursor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

/// The store. Thread-safe: writes are serialised on one connection, reads use a pool.
class Store {
 public:
  static constexpr int kBusyTimeoutMs = 10000;
  static constexpr std::size_t kDefaultReaders = 8;

  /// Opens (creating if needed) the database at `path` and applies pending migrations. Every
  /// connection waits up to `busyTimeoutMs` for another connection's lock.
  explicit Store(const std::string& path, std::size_t readers = kDefaultReaders,
                 int busyTimeoutMs = kBusyTimeoutMs);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  /// Number of migrations compiled in (the version a fresh database ends at).
  static int latestVersion();
  /// Applies migrations to the database at `path` up to `version` only (for migration tests).
  static void migrateTo(const std::string& path, int version);
  /// PRAGMA user_version of the open database.
  int schemaVersion();

  /// Folds the write-ahead log back into the database and truncates it
  /// (PRAGMA wal_checkpoint(TRUNCATE)); true when every frame was checkpointed, false when a
  /// reader kept some (they go at a later checkpoint). The daemon calls it periodically.
  bool checkpointWal();

  // ---- studies
  /// Inserts the study (unless one with this id exists) and its jobs (reusing existing ones
  /// with the same hash), all in one transaction.
  StudyInsertOutcome insertStudy(const StudyRecord& study, const std::vector<NewJob>& jobs);
  std::optional<StudyRecord> study(const std::string& id);
  /// The newest `limit` studies, newest first.
  std::vector<StudyRecord> studies(int limit);
  std::vector<StudyMember> studyMembers(const std::string& studyId);
  /// A text that changes whenever the study's membership, one of its jobs' states or one of
  /// its results changes (re-ingested included); "" when there is no such study. What the
  /// caches of a study's aggregated results and plots are keyed on.
  std::string studyFingerprint(const std::string& studyId);
  /// One aggregated response of a study (results, a plot, the report) as study_cache holds it.
  struct CachedResponse {
    std::string contentType;
    std::string body;
  };
  /// The response stored for the study under `name`, if it was made at this fingerprint.
  std::optional<CachedResponse> findStudyCache(const std::string& studyId, const std::string& name,
                                               const std::string& fingerprint);
  /// Stores (or replaces) the study's response under `name`; false if there is no such study.
  bool putStudyCache(const std::string& studyId, const std::string& name,
                     const std::string& fingerprint, const CachedResponse& response);
  /// Ids of the studies a job belongs to.
  std::vector<std::string> studiesOfJob(const std::string& jobId);
  /// Ids of the studies with a job that ended (succeeded, failed, cancelled) at or after
  /// `since` [s since the epoch], oldest study first.
  std::vector<std::string> studiesWithJobsEndedSince(double since);
  /// Deletes a study and, in the same transaction, those of its jobs that no other study uses
  /// (with their results, tables and plots). Returns the ids of the deleted jobs, or nullopt
  /// when there is no such study.
  std::optional<StudyDeleteOutcome> deleteStudy(const std::string& studyId);

  // ---- jobs
  std::optional<JobRecord> job(const std::string& id);
  /// The jobs that match `filter`, newest first.
  std::vector<JobRecord> jobs(const JobFilter& filter);
  std::map<JobState, std::int64_t> jobCounts();
  /// The next queued job, fair across studies: from the study with the fewest running jobs,
  /// then the one served longest ago, then the oldest; within it, the first in sweep order.
  std::optional<JobRecord> nextQueued();
  /// The same, among the jobs whose executor (the `kind` of their request, or
  /// `defaultExecutor` when they made none) is one of `executors` (all when it is empty).
  std::optional<JobRecord> nextQueued(const std::vector<std::string>& executors,
                                      const std::string& defaultExecutor);
  /// queued → running (or running → running with a new pid or Slurm job id); false when the
  /// job was neither queued nor running any more.
  bool markRunning(const std::string& id, const std::string& executor,
                   std::optional<std::int64_t> pid,
                   std::optional<std::int64_t> slurmJobId = std::nullopt);
  void updateProgress(const std::string& id, const JobProgress& progress);
  /// running → queued (shutdown, or a crash to retry: `countAttempt`).
  void requeue(const std::string& id, bool countAttempt);
  /// → failed with an error JSON object.
  void markFailed(const std::string& id, const std::string& errorJson, bool countAttempt);
  /// queued | running → cancelled; false if already terminal.
  bool markCancelled(const std::string& id);
  /// Every job left `running` by a previous daemon: their ids and worker pids.
  std::vector<JobRecord> runningJobs();

  // ---- results
  /// Starts ingesting the result of a job (deletes any partial bulk rows first).
  std::unique_ptr<ResultIngest> beginIngest(const std::string& jobId);
  std::optional<StoredResult> result(const std::string& jobId);
  std::optional<std::string> plot(const std::string& jobId, const std::string& name);
  std::vector<std::string> plotNames(const std::string& jobId);
  std::unique_ptr<ContactCursor> contacts(const std::string& jobId);
  std::unique_ptr<ParticleCursor> particles(const std::string& jobId);
  std::int64_t contactCount(const std::string& jobId);

  /// Runs one SELECT on a query worker's read-only connection with an authorizer that allows
  /// reads and a list of functions only, a watchdog that interrupts it after
  /// `limits.maxSeconds`, and the row and result-size limits. Blocks the calling thread until
  /// the outcome (at most about `limits.maxSeconds`); "query_busy" when the pool is full.
  QueryOutcome readOnlyQuery(const std::string& sql, const QueryLimits& limits);

  /// Sets the size of the query pool, started by the first readOnlyQuery (defaults otherwise).
  /// Throws std::invalid_argument for workers < 1 or maxQueued < 0, std::logic_error once the
  /// pool has started.
  void configureQueries(const QueryPoolConfig& config);

  /// Current Unix time in seconds.
  static double now();

  /// Opaque implementation (named by the cursors; not part of the API).
  struct Impl;

 private:
  std::unique_ptr<Impl> m_impl;
};

}  // namespace granular::schema
