#include "granular/schema/Store.hpp"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>

#include "Migrations.hpp"
#include "ReadOnlyQuery.hpp"
#include "Sqlite.hpp"

namespace granular::schema {

using detail::Database;
using detail::Statement;
using detail::Transaction;

namespace {

constexpr int kWriterCacheKiB = 65536;  ///< page cache of the writer (bulk ingest)

constexpr int kReadFlags = SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX;
constexpr int kWriteFlags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;

constexpr const char* kStateNames[] = {"queued", "running", "succeeded", "failed", "cancelled"};

// The first column of every row that `s` returns, as text.
std::vector<std::string> firstColumnTexts(Statement& s) {
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.columnText(0));
  return out;
}

// The columns readJob() expects, in this order.
#define GRANULAR_JOB_COLUMNS                                                                  \
  "key, id, hash, params, analysis, engine_version, seed, state, attempts, step, steps_max, " \
  "progress, kinetic_energy, particle_steps_per_s, created_at, started_at, finished_at, "     \
  "error, executor, worker_pid, executor_request, slurm_job_id"

JobRecord readJob(const Statement& s) {
  JobRecord r;
  r.key = s.columnInt(0);
  r.id = s.columnText(1);
  r.hash = s.columnText(2);
  r.params = s.columnText(3);
  r.analysis = s.columnText(4);
  r.engineVersion = s.columnText(5);
  r.seed = s.columnInt(6);
  parseJobState(s.columnText(7), r.state);
  r.attempts = static_cast<int>(s.columnInt(8));
  r.step = s.columnInt(9);
  r.stepsMax = s.columnInt(10);
  r.progress = s.columnDouble(11);
  r.kineticEnergy = s.columnOptionalDouble(12);
  r.particleStepsPerSecond = s.columnOptionalDouble(13);
  r.createdAt = s.columnDouble(14);
  r.startedAt = s.columnOptionalDouble(15);
  r.finishedAt = s.columnOptionalDouble(16);
  r.error = s.columnText(17);
  r.executor = s.columnText(18);
  if (!s.isNull(19)) r.workerPid = s.columnInt(19);
  r.executorRequest = s.columnText(20);
  if (!s.isNull(21)) r.slurmJobId = s.columnInt(21);
  return r;
}

StudyRecord readStudy(const Statement& s) {
  StudyRecord r;
  r.key = s.columnInt(0);
  r.id = s.columnText(1);
  r.name = s.columnText(2);
  r.spec = s.columnText(3);
  r.createdAt = s.columnDouble(4);
  return r;
}

void applyMigrations(Database& db, int target) {
  const auto& all = detail::migrations();
  const int current = db.userVersion();
  if (current > static_cast<int>(all.size())) {
    throw StoreError(SQLITE_ERROR, "database schema version " + std::to_string(current) +
                                       " is newer than this program's (" +
                                       std::to_string(all.size()) + ")");
  }
  for (int version = current + 1; version <= target; ++version) {
    Transaction tx(db);
    db.exec(all[static_cast<std::size_t>(version - 1)].sql);
    const std::string pragma = "PRAGMA user_version = " + std::to_string(version);
    db.exec(pragma.c_str());
    tx.commit();
  }
}

std::int64_t jobKey(Database& db, const std::string& id) {
  auto s = db.prepare("SELECT key FROM jobs WHERE id = ?");
  s->bind(1, id);
  if (!s->step()) throw StoreError(SQLITE_NOTFOUND, "no job " + id);
  return s->columnInt(0);
}

}  // namespace

const char* jobStateName(JobState state) { return kStateNames[static_cast<int>(state)]; }

bool parseJobState(const std::string& name, JobState& out) {
  for (int k = 0; k < 5; ++k) {
    if (name == kStateNames[k]) {
      out = static_cast<JobState>(k);
      return true;
    }
  }
  return false;
}

bool isTerminal(JobState state) {
  return state == JobState::Succeeded || state == JobState::Failed || state == JobState::Cancelled;
}

double Store::now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

// ---------------------------------------------------------------------------------------------

struct Store::Impl {
  std::string path;
  std::mutex writeMutex;
  std::unique_ptr<Database> writer;

  std::mutex poolMutex;
  std::condition_variable poolReady;
  std::vector<std::unique_ptr<Database>> idleReaders;

  std::mutex queryMutex;
  QueryPoolConfig queryConfig;
  std::unique_ptr<detail::QueryPool> queryPool;  ///< started by the first query

  /// A reader borrowed from the pool, returned on destruction.
  class Lease {
   public:
    Lease(Impl& impl, std::unique_ptr<Database> db) : m_impl(&impl), m_db(std::move(db)) {}
    Lease(Lease&& other) noexcept = default;
    ~Lease() {
      if (!m_db) return;
      std::lock_guard lock(m_impl->poolMutex);
      m_impl->idleReaders.push_back(std::move(m_db));
      m_impl->poolReady.notify_one();
    }
    Database& db() { return *m_db; }

   private:
    Impl* m_impl;
    std::unique_ptr<Database> m_db;
  };

  Lease reader() {
    std::unique_lock lock(poolMutex);
    poolReady.wait(lock, [&] { return !idleReaders.empty(); });
    auto db = std::move(idleReaders.back());
    idleReaders.pop_back();
    return Lease(*this, std::move(db));
  }
};

Store::Store(const std::string& path, std::size_t readers, int busyTimeoutMs)
    : m_impl(std::make_unique<Impl>()) {
  m_impl->path = path;
  m_impl->writer = std::make_unique<Database>(path, kWriteFlags, busyTimeoutMs);
  Database& w = *m_impl->writer;
  {
    auto s = w.prepare("PRAGMA journal_mode = WAL");
    if (!s->step() || s->columnText(0) != "wal") {
      throw StoreError(SQLITE_ERROR, "could not switch " + path + " to WAL mode");
    }
  }
  w.exec("PRAGMA synchronous = NORMAL");
  // after a checkpoint the log file shrinks back to at most this size
  w.exec("PRAGMA journal_size_limit = 67108864");
  const std::string cache = "PRAGMA cache_size = -" + std::to_string(kWriterCacheKiB);
  w.exec(cache.c_str());
  applyMigrations(w, latestVersion());
  for (std::size_t k = 0; k < std::max<std::size_t>(readers, 1); ++k) {
    m_impl->idleReaders.push_back(std::make_unique<Database>(path, kReadFlags, busyTimeoutMs));
  }
}

Store::~Store() = default;

int Store::latestVersion() { return static_cast<int>(detail::migrations().size()); }

void Store::migrateTo(const std::string& path, int version) {
  Database db(path, kWriteFlags, kBusyTimeoutMs);
  applyMigrations(db, version);
}

bool Store::checkpointWal() {
  std::lock_guard lock(m_impl->writeMutex);
  auto s = m_impl->writer->prepare("PRAGMA wal_checkpoint(TRUNCATE)");
  // one row: busy (1 when a reader blocked it), frames in the log, frames checkpointed
  return s->step() && s->columnInt(0) == 0;
}

int Store::schemaVersion() {
  auto lease = m_impl->reader();
  return lease.db().userVersion();
}

// ---- studies --------------------------------------------------------------------------------

StudyInsertOutcome Store::insertStudy(const StudyRecord& study, const std::vector<NewJob>& jobs) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  Transaction tx(db);
  StudyInsertOutcome outcome;
  std::int64_t studyKey = 0;
  {
    auto s = db.prepare("SELECT key FROM studies WHERE id = ?");
    s->bind(1, study.id);
    if (s->step()) studyKey = s->columnInt(0);
  }
  if (studyKey == 0) {
    auto s = db.prepare(
        "INSERT INTO studies (id, name, spec, created_at) VALUES (?, ?, ?, ?) RETURNING key");
    s->bind(1, study.id);
    s->bind(2, study.name);
    s->bind(3, study.spec);
    s->bind(4, now());
    if (!s->step()) throw StoreError(SQLITE_ERROR, "insert study returned no key");
    studyKey = s->columnInt(0);
    outcome.studyCreated = true;
  }
  int position = 0;
  for (const NewJob& job : jobs) {
    {
      auto s = db.prepare(
          "INSERT INTO jobs (id, hash, params, analysis, engine_version, seed, created_at, "
          "executor_request) VALUES (?, ?, ?, ?, ?, ?, ?, NULLIF(?, '')) "
          "ON CONFLICT (hash) DO NOTHING");
      s->bind(1, job.id);
      s->bind(2, job.hash);
      s->bind(3, job.params);
      s->bind(4, job.analysis);
      s->bind(5, job.engineVersion);
      s->bind(6, job.seed);
      s->bind(7, now());
      s->bind(8, job.executorRequest);
      s->run();
      if (sqlite3_changes(db.handle()) > 0) {
        ++outcome.newJobs;
      } else {
        ++outcome.reusedJobs;
      }
    }
    {
      auto s = db.prepare(
          "UPDATE jobs SET state = 'queued', attempts = 0, error = NULL, step = 0, progress = 0, "
          "finished_at = NULL, started_at = NULL, executor_request = NULLIF(?, ''), "
          "slurm_job_id = NULL WHERE hash = ? AND state IN ('failed', 'cancelled')");
      s->bind(1, job.executorRequest);
      s->bind(2, job.hash);
      s->run();
      outcome.requeuedJobs += sqlite3_changes(db.handle());
    }
    {
      auto s = db.prepare(
          "INSERT INTO study_jobs (study, job, position, sweep) "
          "SELECT ?, key, ?, ? FROM jobs WHERE hash = ? ON CONFLICT DO NOTHING");
      s->bind(1, studyKey);
      s->bind(2, position++);
      s->bind(3, job.sweep);
      s->bind(4, job.hash);
      s->run();
    }
  }
  tx.commit();
  return outcome;
}

std::optional<StudyRecord> Store::study(const std::string& id) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare("SELECT key, id, name, spec, created_at FROM studies WHERE id = ?");
  s->bind(1, id);
  if (!s->step()) return std::nullopt;
  return readStudy(*s);
}

std::vector<StudyRecord> Store::studies(int limit) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT key, id, name, spec, created_at FROM studies ORDER BY key DESC LIMIT ?");
  s->bind(1, limit);
  std::vector<StudyRecord> out;
  while (s->step()) out.push_back(readStudy(*s));
  return out;
}

std::vector<StudyMember> Store::studyMembers(const std::string& studyId) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT j.id, sj.position, sj.sweep FROM study_jobs sj JOIN studies s ON s.key = sj.study "
      "JOIN jobs j ON j.key = sj.job WHERE s.id = ? ORDER BY sj.position");
  s->bind(1, studyId);
  std::vector<StudyMember> out;
  while (s->step()) {
    out.push_back({s->columnText(0), static_cast<int>(s->columnInt(1)), s->columnText(2)});
  }
  return out;
}

std::string Store::studyFingerprint(const std::string& studyId) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT s.key, (SELECT group_concat(x, ',') FROM (SELECT j.id || ':' || j.state || ':' || "
      "j.attempts || ':' || ifnull(r.ingested_at, '') AS x FROM study_jobs sj "
      "JOIN jobs j ON j.key = sj.job LEFT JOIN results r ON r.job = j.key "
      "WHERE sj.study = s.key ORDER BY sj.position)) FROM studies s WHERE s.id = ?");
  s->bind(1, studyId);
  if (!s->step()) return "";
  return std::to_string(s->columnInt(0)) + "|" + s->columnText(1);
}

std::optional<Store::CachedResponse> Store::findStudyCache(const std::string& studyId,
                                                           const std::string& name,
                                                           const std::string& fingerprint) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT c.content_type, c.body FROM study_cache c JOIN studies s ON s.key = c.study "
      "WHERE s.id = ? AND c.name = ? AND c.fingerprint = ?");
  s->bind(1, studyId);
  s->bind(2, name);
  s->bind(3, fingerprint);
  if (!s->step()) return std::nullopt;
  return CachedResponse{s->columnText(0), s->columnText(1)};
}

bool Store::putStudyCache(const std::string& studyId, const std::string& name,
                          const std::string& fingerprint, const CachedResponse& response) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "INSERT INTO study_cache (study, name, fingerprint, content_type, body, made_at) "
      "SELECT key, ?2, ?3, ?4, ?5, ?6 FROM studies WHERE id = ?1 "
      "ON CONFLICT (study, name) DO UPDATE SET fingerprint = excluded.fingerprint, "
      "content_type = excluded.content_type, body = excluded.body, made_at = excluded.made_at");
  s->bind(1, studyId);
  s->bind(2, name);
  s->bind(3, fingerprint);
  s->bind(4, response.contentType);
  s->bind(5, response.body);
  s->bind(6, now());
  s->run();
  return sqlite3_changes(db.handle()) > 0;
}

std::vector<std::string> Store::studiesOfJob(const std::string& jobId) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT s.id FROM study_jobs sj JOIN studies s ON s.key = sj.study "
      "JOIN jobs j ON j.key = sj.job WHERE j.id = ? ORDER BY s.key");
  s->bind(1, jobId);
  return firstColumnTexts(*s);
}

std::vector<std::string> Store::studiesWithJobsEndedSince(double since) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT DISTINCT s.id FROM study_jobs sj JOIN studies s ON s.key = sj.study "
      "JOIN jobs j ON j.key = sj.job WHERE j.finished_at >= ? ORDER BY s.key");
  s->bind(1, since);
  return firstColumnTexts(*s);
}

std::optional<StudyDeleteOutcome> Store::deleteStudy(const std::string& studyId) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  Transaction tx(db);
  std::int64_t studyKey = 0;
  {
    auto s = db.prepare("SELECT key FROM studies WHERE id = ?");
    s->bind(1, studyId);
    if (!s->step()) return std::nullopt;
    studyKey = s->columnInt(0);
  }
  StudyDeleteOutcome outcome;
  std::vector<std::int64_t> orphans;
  {
    auto s = db.prepare(
        "SELECT j.key, j.id, (SELECT COUNT(*) FROM study_jobs o WHERE o.job = j.key AND "
        "o.study <> ?1) FROM study_jobs sj JOIN jobs j ON j.key = sj.job WHERE sj.study = ?1 "
        "ORDER BY sj.position");
    s->bind(1, studyKey);
    while (s->step()) {
      if (s->columnInt(2) > 0) {
        outcome.keptJobs.push_back(s->columnText(1));
      } else {
        orphans.push_back(s->columnInt(0));
        outcome.deletedJobs.push_back(s->columnText(1));
      }
    }
  }
  {
    auto s = db.prepare("DELETE FROM studies WHERE key = ?");
    s->bind(1, studyKey);
    s->run();
  }
  for (const std::int64_t key : orphans) {
    auto s = db.prepare("DELETE FROM jobs WHERE key = ?");
    s->bind(1, key);
    s->run();
  }
  tx.commit();
  return outcome;
}

// ---- jobs -----------------------------------------------------------------------------------

std::optional<JobRecord> Store::job(const std::string& id) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare("SELECT " GRANULAR_JOB_COLUMNS " FROM jobs WHERE id = ?");
  s->bind(1, id);
  if (!s->step()) return std::nullopt;
  return readJob(*s);
}

std::vector<JobRecord> Store::jobs(const JobFilter& filter) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT " GRANULAR_JOB_COLUMNS
      " FROM jobs WHERE (?1 IS NULL OR state = ?1) AND (?2 IS NULL OR key IN "
      "(SELECT sj.job FROM study_jobs sj JOIN studies s ON s.key = sj.study WHERE s.id = ?2)) "
      "ORDER BY key DESC LIMIT ?3");
  if (filter.state) s->bind(1, std::string_view(jobStateName(*filter.state)));
  if (filter.studyId) s->bind(2, *filter.studyId);
  s->bind(3, filter.limit);
  std::vector<JobRecord> out;
  while (s->step()) out.push_back(readJob(*s));
  return out;
}

std::map<JobState, std::int64_t> Store::jobCounts() {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state");
  std::map<JobState, std::int64_t> out;
  for (int k = 0; k < 5; ++k) out[static_cast<JobState>(k)] = 0;
  while (s->step()) {
    JobState state{};
    if (parseJobState(s->columnText(0), state)) out[state] = s->columnInt(1);
  }
  return out;
}

std::optional<JobRecord> Store::nextQueued() { return nextQueued({}, {}); }

std::optional<JobRecord> Store::nextQueued(const std::vector<std::string>& executors,
                                           const std::string& defaultExecutor) {
  std::optional<std::string> filter;  // NULL: every executor
  std::string list = "[";
  for (const std::string& name : executors) {
    if (list.size() > 1) list += ',';
    list += '"';
    for (char c : name) {
      if (c == '"' || c == '\\') list += '\\';
      list += c;
    }
    list += '"';
  }
  list += ']';
  if (!executors.empty()) filter = list;
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  // ?1: the executors with room (a JSON array; NULL for all), ?2: the executor of jobs that
  // asked for none
  auto s = db.prepare(
      "WITH members AS (SELECT sj.study, sj.position, sj.job, j.state, j.started_at, "
      "COALESCE(json_extract(j.executor_request, '$.kind'), ?2) AS executor "
      "FROM study_jobs sj JOIN jobs j ON j.key = sj.job), "
      "waiting AS (SELECT study, MIN(position) AS position FROM members "
      "WHERE state = 'queued' AND (?1 IS NULL OR executor IN (SELECT value FROM json_each(?1))) "
      "GROUP BY study), "
      "load AS (SELECT study, SUM(state = 'running') AS running, MAX(started_at) AS last_start "
      "FROM members GROUP BY study), "
      "pick AS (SELECT w.study, w.position FROM waiting w JOIN load l ON l.study = w.study "
      "ORDER BY l.running, l.last_start IS NOT NULL, l.last_start, w.study LIMIT 1) "
      "SELECT " GRANULAR_JOB_COLUMNS
      " FROM jobs WHERE key = (SELECT sj.job FROM study_jobs sj "
      "JOIN pick p ON sj.study = p.study AND sj.position = p.position)");
  if (filter) {
    s->bind(1, *filter);
  } else {
    s->bindNull(1);
  }
  s->bind(2, defaultExecutor);
  if (!s->step()) return std::nullopt;
  return readJob(*s);
}

bool Store::markRunning(const std::string& id, const std::string& executor,
                        std::optional<std::int64_t> pid, std::optional<std::int64_t> slurmJobId) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "UPDATE jobs SET state = 'running', executor = ?, worker_pid = ?, slurm_job_id = ?, "
      "started_at = COALESCE(started_at, ?) WHERE id = ? AND state IN ('queued', 'running')");
  s->bind(1, executor);
  s->bind(2, pid);
  s->bind(3, slurmJobId);
  s->bind(4, now());
  s->bind(5, id);
  s->run();
  return sqlite3_changes(db.handle()) > 0;
}

void Store::updateProgress(const std::string& id, const JobProgress& p) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "UPDATE jobs SET step = ?, steps_max = ?, progress = ?, kinetic_energy = ?, "
      "particle_steps_per_s = ? WHERE id = ? AND state = 'running'");
  s->bind(1, p.step);
  s->bind(2, p.stepsMax);
  s->bind(3, p.fraction);
  s->bind(4, p.kineticEnergy);
  s->bind(5, p.particleStepsPerSecond);
  s->bind(6, id);
  s->run();
}

void Store::requeue(const std::string& id, bool countAttempt) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "UPDATE jobs SET state = 'queued', worker_pid = NULL, slurm_job_id = NULL, "
      "attempts = attempts + ? WHERE id = ? AND state = 'running'");
  s->bind(1, countAttempt ? 1 : 0);
  s->bind(2, id);
  s->run();
}

void Store::markFailed(const std::string& id, const std::string& errorJson, bool countAttempt) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "UPDATE jobs SET state = 'failed', error = ?, worker_pid = NULL, finished_at = ?, "
      "attempts = attempts + ? WHERE id = ? AND state IN ('queued', 'running')");
  s->bind(1, errorJson);
  s->bind(2, now());
  s->bind(3, countAttempt ? 1 : 0);
  s->bind(4, id);
  s->run();
}

bool Store::markCancelled(const std::string& id) {
  std::lock_guard lock(m_impl->writeMutex);
  Database& db = *m_impl->writer;
  auto s = db.prepare(
      "UPDATE jobs SET state = 'cancelled', worker_pid = NULL, finished_at = ? "
      "WHERE id = ? AND state IN ('queued', 'running')");
  s->bind(1, now());
  s->bind(2, id);
  s->run();
  return sqlite3_changes(db.handle()) > 0;
}

std::vector<JobRecord> Store::runningJobs() {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare("SELECT " GRANULAR_JOB_COLUMNS
                              " FROM jobs WHERE state = 'running' ORDER BY key");
  std::vector<JobRecord> out;
  while (s->step()) out.push_back(readJob(*s));
  return out;
}

// ---- results --------------------------------------------------------------------------------

struct ResultIngest::Impl {
  std::unique_lock<std::mutex> lock;
  Database* db;
  std::int64_t job;
  std::string jobId;
  std::optional<Transaction> tx;
  std::int64_t nextContact = 0;
};

ResultIngest::ResultIngest(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
ResultIngest::~ResultIngest() = default;

void ResultIngest::addParticle(const Particle& p) {
  auto s = m_impl->db->prepare(
      "INSERT INTO particles (job, id, x, y, z, vx, vy, vz, wx, wy, wz, radius, frozen) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s->bind(1, m_impl->job);
  s->bind(2, p.id);
  for (int k = 0; k < 3; ++k) {
    s->bind(3 + k, p.position[k]);
    s->bind(6 + k, p.velocity[k]);
    s->bind(9 + k, p.spin[k]);
  }
  s->bind(12, p.radius);
  s->bind(13, p.frozen ? 1 : 0);
  s->run();
}

void ResultIngest::addContact(const Contact& c) {
  auto s = m_impl->db->prepare(
      "INSERT INTO contacts (job, seq, i, j, kind, wall, fnx, fny, fnz, ftx, fty, ftz, cx, cy, "
      "cz, overlap, nx, ny, nz) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s->bind(1, m_impl->job);
  s->bind(2, m_impl->nextContact++);
  s->bind(3, c.i);
  if (c.kind == ContactKind::ParticleWall || c.j < 0) {
    s->bindNull(4);
  } else {
    s->bind(4, c.j);
  }
  s->bind(5, std::string_view(contactKindName(c.kind)));
  if (c.wall == WallKind::None) {
    s->bindNull(6);
  } else {
    s->bind(6, std::string_view(wallKindName(c.wall)));
  }
  for (int k = 0; k < 3; ++k) {
    s->bind(7 + k, c.normalForce[k]);
    s->bind(10 + k, c.tangentialForce[k]);
    s->bind(13 + k, c.point[k]);
    s->bind(17 + k, c.normal[k]);
  }
  s->bind(16, c.overlap);
  s->run();
}

void ResultIngest::addStatistic(const std::string& name, const std::string& json) {
  auto s = m_impl->db->prepare("INSERT INTO statistics (job, name, value) VALUES (?, ?, ?)");
  s->bind(1, m_impl->job);
  s->bind(2, name);
  s->bind(3, json);
  s->run();
}

void ResultIngest::addPlot(const std::string& name, const std::string& svg) {
  auto s = m_impl->db->prepare("INSERT INTO plots (job, name, svg) VALUES (?, ?, ?)");
  s->bind(1, m_impl->job);
  s->bind(2, name);
  s->bind(3, svg);
  s->run();
}

bool ResultIngest::commit(const std::string& state, const std::string& params,
                          const std::string& packing, const std::string& run,
                          const std::string& warnings) {
  Database& db = *m_impl->db;
  {
    auto s = db.prepare(
        "INSERT INTO results (job, state, params, packing, run, warnings, ingested_at) "
        "VALUES (?, ?, ?, ?, ?, ?, ?)");
    s->bind(1, m_impl->job);
    s->bind(2, state);
    s->bind(3, params);
    s->bind(4, packing);
    s->bind(5, run);
    s->bind(6, warnings);
    s->bind(7, Store::now());
    s->run();
  }
  {
    auto s = db.prepare(
        "UPDATE jobs SET state = 'succeeded', progress = 1, worker_pid = NULL, error = NULL, "
        "finished_at = ? WHERE key = ? AND state = 'running'");
    s->bind(1, Store::now());
    s->bind(2, m_impl->job);
    s->run();
    if (sqlite3_changes(db.handle()) == 0) return false;  // cancelled meanwhile: roll back
  }
  m_impl->tx->commit();
  return true;
}

std::unique_ptr<ResultIngest> Store::beginIngest(const std::string& jobId) {
  auto impl = std::make_unique<ResultIngest::Impl>();
  impl->lock = std::unique_lock(m_impl->writeMutex);
  impl->db = m_impl->writer.get();
  impl->jobId = jobId;
  impl->tx.emplace(*impl->db);
  impl->job = jobKey(*impl->db, jobId);
  for (const char* sql :
       {"DELETE FROM contacts WHERE job = ?", "DELETE FROM particles WHERE job = ?",
        "DELETE FROM statistics WHERE job = ?", "DELETE FROM plots WHERE job = ?",
        "DELETE FROM results WHERE job = ?"}) {
    auto s = impl->db->prepare(sql);
    s->bind(1, impl->job);
    s->run();
  }
  return std::unique_ptr<ResultIngest>(new ResultIngest(std::move(impl)));
}

std::optional<StoredResult> Store::result(const std::string& jobId) {
  auto lease = m_impl->reader();
  Database& db = lease.db();
  StoredResult out;
  std::int64_t key = 0;
  {
    auto s = db.prepare(
        "SELECT r.job, r.state, r.params, r.packing, r.run, r.warnings FROM results r "
        "JOIN jobs j ON j.key = r.job WHERE j.id = ?");
    s->bind(1, jobId);
    if (!s->step()) return std::nullopt;
    key = s->columnInt(0);
    out.state = s->columnText(1);
    out.params = s->columnText(2);
    out.packing = s->columnText(3);
    out.run = s->columnText(4);
    out.warnings = s->columnText(5);
  }
  auto s = db.prepare("SELECT name, value FROM statistics WHERE job = ? ORDER BY name");
  s->bind(1, key);
  while (s->step()) out.statistics.emplace_back(s->columnText(0), s->columnText(1));
  return out;
}

std::optional<std::string> Store::plot(const std::string& jobId, const std::string& name) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT p.svg FROM plots p JOIN jobs j ON j.key = p.job WHERE j.id = ? AND p.name = ?");
  s->bind(1, jobId);
  s->bind(2, name);
  if (!s->step()) return std::nullopt;
  return s->columnText(0);
}

std::vector<std::string> Store::plotNames(const std::string& jobId) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT p.name FROM plots p JOIN jobs j ON j.key = p.job WHERE j.id = ? ORDER BY p.name");
  s->bind(1, jobId);
  return firstColumnTexts(*s);
}

std::int64_t Store::contactCount(const std::string& jobId) {
  auto lease = m_impl->reader();
  auto s = lease.db().prepare(
      "SELECT COUNT(*) FROM contacts WHERE job = (SELECT key FROM jobs WHERE id = ?)");
  s->bind(1, jobId);
  return s->step() ? s->columnInt(0) : 0;
}

// Cursors own a connection of their own instead of a pooled one: a streamed response holds
// its cursor across network writes, and must never starve the short requests of the pool.
struct ContactCursor::Impl {
  std::unique_ptr<Database> db;
  std::unique_ptr<Statement> statement;
};

ContactCursor::ContactCursor(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
ContactCursor::~ContactCursor() = default;

bool ContactCursor::next(Contact& c) {
  Statement& s = *m_impl->statement;
  if (!s.step()) return false;
  c.i = s.columnInt(0);
  c.j = s.isNull(1) ? -1 : s.columnInt(1);
  const std::string_view kind = s.columnTextView(2);
  c.kind = kind == "pp"   ? ContactKind::ParticleParticle
           : kind == "pf" ? ContactKind::ParticleFrozen
                          : ContactKind::ParticleWall;
  const std::string_view wall = s.columnTextView(3);
  c.wall = wall == "base"       ? WallKind::Base
           : wall == "cylinder" ? WallKind::Cylinder
                                : WallKind::None;
  for (int k = 0; k < 3; ++k) {
    c.normalForce[k] = s.columnDouble(4 + k);
    c.tangentialForce[k] = s.columnDouble(7 + k);
    c.point[k] = s.columnDouble(10 + k);
    c.normal[k] = s.columnDouble(14 + k);
  }
  c.overlap = s.columnDouble(13);
  return true;
}

std::unique_ptr<ContactCursor> Store::contacts(const std::string& jobId) {
  auto impl = std::make_unique<ContactCursor::Impl>();
  impl->db = std::make_unique<Database>(m_impl->path, kReadFlags, kBusyTimeoutMs);
  impl->statement = std::make_unique<Statement>(
      impl->db->handle(),
      "SELECT i, j, kind, wall, fnx, fny, fnz, ftx, fty, ftz, cx, cy, cz, overlap, nx, ny, nz "
      "FROM contacts WHERE job = (SELECT key FROM jobs WHERE id = ?) ORDER BY seq");
  impl->statement->bind(1, jobId);
  return std::unique_ptr<ContactCursor>(new ContactCursor(std::move(impl)));
}

struct ParticleCursor::Impl {
  std::unique_ptr<Database> db;
  std::unique_ptr<Statement> statement;
};

ParticleCursor::ParticleCursor(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
ParticleCursor::~ParticleCursor() = default;

bool ParticleCursor::next(Particle& p) {
  Statement& s = *m_impl->statement;
  if (!s.step()) return false;
  p.id = s.columnInt(0);
  for (int k = 0; k < 3; ++k) {
    p.position[k] = s.columnDouble(1 + k);
    p.velocity[k] = s.columnDouble(4 + k);
    p.spin[k] = s.columnDouble(7 + k);
  }
  p.radius = s.columnDouble(10);
  p.frozen = s.columnInt(11) != 0;
  return true;
}

std::unique_ptr<ParticleCursor> Store::particles(const std::string& jobId) {
  auto impl = std::make_unique<ParticleCursor::Impl>();
  impl->db = std::make_unique<Database>(m_impl->path, kReadFlags, kBusyTimeoutMs);
  impl->statement = std::make_unique<Statement>(
      impl->db->handle(),
      "SELECT id, x, y, z, vx, vy, vz, wx, wy, wz, radius, frozen FROM particles "
      "WHERE job = (SELECT key FROM jobs WHERE id = ?) ORDER BY id");
  impl->statement->bind(1, jobId);
  return std::unique_ptr<ParticleCursor>(new ParticleCursor(std::move(impl)));
}

QueryOutcome Store::readOnlyQuery(const std::string& sql, const QueryLimits& limits) {
  detail::QueryPool* pool = nullptr;
  {
    std::lock_guard lock(m_impl->queryMutex);
    if (!m_impl->queryPool) {
      m_impl->queryPool = std::make_unique<detail::QueryPool>(m_impl->path, m_impl->queryConfig);
    }
    pool = m_impl->queryPool.get();
  }
  return pool->run(sql, limits);
}

void Store::configureQueries(const QueryPoolConfig& config) {
  if (config.workers < 1 || config.maxQueued < 0) {
    throw std::invalid_argument("query pool: workers = " + std::to_string(config.workers) +
                                " must be >= 1 and queued = " + std::to_string(config.maxQueued) +
                                " >= 0");
  }
  std::lock_guard lock(m_impl->queryMutex);
  if (m_impl->queryPool) throw std::logic_error("the query pool has started already");
  m_impl->queryConfig = config;
}

}  // namespace granular::schema
