#include "ReadOnlyQuery.hpp"

#include <strings.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <boost/json.hpp>
#include <cmath>
#include <stdexcept>

#include "granular/schema/JobSpecJson.hpp"

namespace granular::schema::detail {

namespace {

constexpr int kProgressInstructions = 1000;  ///< VM steps between deadline checks
constexpr int kMaxValueBytes = 1 << 20;      ///< longest string or blob a query may build
constexpr int kMaxCompoundSelect = 50;
constexpr int kMaxColumns = 100;  ///< result columns (each value <= kMaxValueBytes)
constexpr int kMaxFunctionArguments = 32;
constexpr int kMaxLikePatternBytes = 256;  ///< LIKE/GLOB cost is value length x pattern length
constexpr int kQueryCacheKiB = 16384;      ///< page cache (and in-memory sort) per connection

/// Nice value of the query workers: a CPU-bound query yields to the HTTP threads.
constexpr int kWorkerNice = 10;

/// How long the caller waits past the deadline for a worker to report the interrupt.
constexpr auto kCallerGrace = std::chrono::milliseconds(250);

// Memory of one query. sqlite3_hard_heap_limit64 would be the simplest cap, but it is one limit
// for the whole process: a single large query would make the writer's ingest and every other
// reader fail with SQLITE_NOMEM. So the cap is built per connection instead: no value longer
// than kMaxValueBytes (SQLITE_LIMIT_LENGTH, which also bounds group_concat and the like), at most
// kMaxColumns values per row and kMaxFunctionArguments per call, a page cache of kQueryCacheKiB
// that also bounds the in-memory part of a sort, temporary tables and sorts spilled to files
// (temp_store = FILE), the SQL text bounded by QueryLimits::maxSqlBytes, and the JSON text of the
// result bounded by QueryLimits::maxResultBytes as it is built. Time is capped by the progress
// handler, the watchdog's sqlite3_interrupt, and the allow-list below, which leaves out the
// functions whose cost inside one call is not bounded by those (the VM checks for interrupts
// only between its instructions).

/// Functions a query may call (lower case, sorted). Left out on purpose: printf and format
/// (a width or precision of 2e9 loops in C for seconds without checking for an interrupt),
/// instr, replace, trim, ltrim and rtrim (value length x argument length in C), zeroblob and
/// randomblob (allocate up to the length limit per call), json_set/insert/replace/remove/patch,
/// load_extension, fts3_tokenizer (returns a pointer, and installs tokenizers), and every
/// function that reports on or changes the connection (changes, sqlite_*, last_insert_rowid).
constexpr const char* kAllowedFunctions[] = {"->",
                                             "->>",
                                             "abs",
                                             "acos",
                                             "acosh",
                                             "asin",
                                             "asinh",
                                             "atan",
                                             "atan2",
                                             "atanh",
                                             "avg",
                                             "ceil",
                                             "ceiling",
                                             "char",
                                             "coalesce",
                                             "cos",
                                             "cosh",
                                             "count",
                                             "cume_dist",
                                             "date",
                                             "datetime",
                                             "degrees",
                                             "dense_rank",
                                             "exp",
                                             "first_value",
                                             "floor",
                                             "glob",
                                             "group_concat",
                                             "hex",
                                             "ifnull",
                                             "iif",
                                             "json",
                                             "json_array",
                                             "json_array_length",
                                             "json_each",
                                             "json_extract",
                                             "json_group_array",
                                             "json_group_object",
                                             "json_object",
                                             "json_quote",
                                             "json_tree",
                                             "json_type",
                                             "json_valid",
                                             "julianday",
                                             "lag",
                                             "last_value",
                                             "lead",
                                             "length",
                                             "like",
                                             "likelihood",
                                             "likely",
                                             "ln",
                                             "log",
                                             "log10",
                                             "log2",
                                             "lower",
                                             "max",
                                             "min",
                                             "mod",
                                             "nth_value",
                                             "ntile",
                                             "nullif",
                                             "percent_rank",
                                             "pi",
                                             "pow",
                                             "power",
                                             "quote",
                                             "radians",
                                             "random",
                                             "rank",
                                             "round",
                                             "row_number",
                                             "sign",
                                             "sin",
                                             "sinh",
                                             "sqrt",
                                             "strftime",
                                             "substr",
                                             "substring",
                                             "sum",
                                             "tan",
                                             "tanh",
                                             "time",
                                             "total",
                                             "trunc",
                                             "typeof",
                                             "unicode",
                                             "unixepoch",
                                             "unlikely",
                                             "upper"};

bool functionAllowed(const char* name) {
  if (name == nullptr) return false;
  for (const char* allowed : kAllowedFunctions) {
    if (::strcasecmp(allowed, name) == 0) return true;
  }
  return false;
}

/// What the authorizer refused, for the error message.
struct AuthState {
  std::string deniedFunction;
};

/// Allows reading tables, calling the allowed functions and recursive CTEs; denies everything
/// else (writes, PRAGMA, ATTACH, transactions, schema changes, other functions).
int authorize(void* data, int action, const char*, const char* name, const char*, const char*) {
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
      return SQLITE_OK;
    case SQLITE_FUNCTION:
      if (functionAllowed(name)) return SQLITE_OK;
      if (auto* state = static_cast<AuthState*>(data); state->deniedFunction.empty()) {
        state->deniedFunction = name != nullptr ? name : "?";
      }
      return SQLITE_DENY;
    default:
      return SQLITE_DENY;
  }
}

int checkDeadline(void* data) {
  return QueryClock::now() > *static_cast<QueryClock::time_point*>(data) ? 1 : 0;
}

bool onlyWhitespaceOrSemicolons(const char* tail) {
  for (; tail != nullptr && *tail != '\0'; ++tail) {
    if (*tail != ' ' && *tail != '\n' && *tail != '\t' && *tail != '\r' && *tail != ';') {
      return false;
    }
  }
  return true;
}

/// Resets the connection's guards whatever happens.
struct GuardScope {
  sqlite3* db;
  ~GuardScope() {
    sqlite3_set_authorizer(db, nullptr, nullptr);
    sqlite3_progress_handler(db, 0, nullptr, nullptr);
  }
};

QueryOutcome fail(const char* code, std::string message) {
  QueryOutcome out;
  out.errorCode = code;
  out.errorMessage = std::move(message);
  return out;
}

QueryOutcome timeout(const QueryLimits& limits) {
  return fail("query_timeout",
              "the query ran longer than the limit of " + formatNumber(limits.maxSeconds) + " s");
}

QueryOutcome forbidden(const AuthState& auth) {
  if (!auth.deniedFunction.empty()) {
    return fail("forbidden_sql",
                "the function " + auth.deniedFunction +
                    "() is not allowed in a query; allowed: " + queryFunctionAllowList());
  }
  return fail("forbidden_sql", "only read-only SELECT statements are allowed");
}

QueryClock::duration seconds(double s) {
  return std::chrono::duration_cast<QueryClock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

const std::string& queryFunctionAllowList() {
  static const std::string list = [] {
    std::string out;
    for (const char* name : kAllowedFunctions) {
      if (!out.empty()) out += ", ";
      out += name;
    }
    return out;
  }();
  return list;
}

void guardQueryConnection(Database& database) {
  sqlite3* db = database.handle();
  sqlite3_limit(db, SQLITE_LIMIT_LENGTH, kMaxValueBytes);
  sqlite3_limit(db, SQLITE_LIMIT_COMPOUND_SELECT, kMaxCompoundSelect);
  sqlite3_limit(db, SQLITE_LIMIT_ATTACHED, 0);
  sqlite3_limit(db, SQLITE_LIMIT_COLUMN, kMaxColumns);
  sqlite3_limit(db, SQLITE_LIMIT_FUNCTION_ARG, kMaxFunctionArguments);
  sqlite3_limit(db, SQLITE_LIMIT_LIKE_PATTERN_LENGTH, kMaxLikePatternBytes);
  database.exec("PRAGMA query_only = 1");
  database.exec("PRAGMA temp_store = FILE");
  const std::string cache = "PRAGMA cache_size = -" + std::to_string(kQueryCacheKiB);
  database.exec(cache.c_str());
}

QueryOutcome runReadOnlyQuery(Database& database, const std::string& sql, const QueryLimits& limits,
                              QueryClock::time_point deadline) {
  if (sql.size() > limits.maxSqlBytes) {
    return fail("invalid_sql",
                "the SQL text is longer than " + std::to_string(limits.maxSqlBytes) + " bytes");
  }
  sqlite3* db = database.handle();
  AuthState auth;
  GuardScope guard{db};
  sqlite3_set_authorizer(db, authorize, &auth);
  sqlite3_progress_handler(db, kProgressInstructions, checkDeadline, &deadline);

  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> stmt(raw, sqlite3_finalize);
  // a refused function fails the prepare with SQLITE_ERROR, a refused action with SQLITE_AUTH
  if (rc != SQLITE_OK && (!auth.deniedFunction.empty() || (rc & 0xff) == SQLITE_AUTH)) {
    return forbidden(auth);
  }
  if ((rc & 0xff) == SQLITE_INTERRUPT) return timeout(limits);
  if (rc != SQLITE_OK) return fail("invalid_sql", sqlite3_errmsg(db));
  if (!stmt) return fail("invalid_sql", "the SQL text holds no statement");
  if (!onlyWhitespaceOrSemicolons(tail)) {
    return fail("invalid_sql", "exactly one statement is allowed");
  }
  if (sqlite3_stmt_readonly(stmt.get()) == 0) return forbidden(AuthState{});

  QueryOutcome out;
  const int columns = sqlite3_column_count(stmt.get());
  for (int c = 0; c < columns; ++c) {
    const char* name = sqlite3_column_name(stmt.get(), c);
    out.columns.emplace_back(name != nullptr ? name : "");
  }
  std::string rows = "[";
  for (;;) {
    const int step = sqlite3_step(stmt.get());
    if (step == SQLITE_DONE) break;
    if (step != SQLITE_ROW) {
      if ((step & 0xff) == SQLITE_INTERRUPT) return timeout(limits);
      if ((step & 0xff) == SQLITE_AUTH) return forbidden(auth);
      return fail("invalid_sql", sqlite3_errmsg(db));
    }
    if (out.rowCount >= limits.maxRows) {
      out.truncated = true;
      break;
    }
    rows += out.rowCount == 0 ? "[" : ",[";
    for (int c = 0; c < columns; ++c) {
      if (c > 0) rows += ',';
      switch (sqlite3_column_type(stmt.get(), c)) {
        case SQLITE_INTEGER:
          rows += std::to_string(sqlite3_column_int64(stmt.get(), c));
          break;
        case SQLITE_FLOAT: {
          const double v = sqlite3_column_double(stmt.get(), c);
          rows += std::isfinite(v) ? formatNumber(v) : "null";
          break;
        }
        case SQLITE_TEXT: {
          const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt.get(), c));
          rows += boost::json::serialize(boost::json::string_view(
              text, static_cast<std::size_t>(sqlite3_column_bytes(stmt.get(), c))));
          break;
        }
        case SQLITE_BLOB:
          rows += "\"<blob " + std::to_string(sqlite3_column_bytes(stmt.get(), c)) + " bytes>\"";
          break;
        default:
          rows += "null";
      }
      if (rows.size() > limits.maxResultBytes) {
        return fail("result_too_large", "the result is larger than " +
                                            std::to_string(limits.maxResultBytes) +
                                            " bytes; select fewer rows or columns");
      }
    }
    rows += ']';
    ++out.rowCount;
  }
  rows += ']';
  out.rowsJson = std::move(rows);
  return out;
}

// ---- the pool -------------------------------------------------------------------------------

/// One query handed to the pool; shared by the caller (who may stop waiting) and the worker.
struct QueryPool::Task {
  std::string sql;
  QueryLimits limits;
  QueryClock::time_point deadline;
  std::mutex mutex;
  std::condition_variable done;
  bool finished = false;
  QueryOutcome outcome;

  void finish(QueryOutcome result) {
    std::lock_guard lock(mutex);
    outcome = std::move(result);
    finished = true;
    done.notify_all();
  }
};

/// A worker thread and its connection; `deadline` and `interrupted` are guarded by the pool's
/// mutex, so that the watchdog never interrupts a query that has already ended.
struct QueryPool::Worker {
  std::unique_ptr<Database> db;
  /// Stepped after each query: sqlite3_interrupt leaves a flag that fails the next prepare,
  /// and SQLite clears it only when a statement starts on a connection with none running.
  std::unique_ptr<Statement> clearInterrupt;
  std::thread thread;
  bool running = false;
  bool interrupted = false;
  QueryClock::time_point deadline{};
};

QueryPool::QueryPool(const std::string& path, const QueryPoolConfig& config) : m_config(config) {
  if (config.workers < 1) {
    throw std::invalid_argument("query workers = " + std::to_string(config.workers) +
                                " must be >= 1");
  }
  if (config.maxQueued < 0) {
    throw std::invalid_argument("queued queries = " + std::to_string(config.maxQueued) +
                                " must be >= 0");
  }
  constexpr int kFlags = SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX;
  constexpr int kBusyTimeoutMs = 5000;
  for (int k = 0; k < config.workers; ++k) {
    auto worker = std::make_unique<Worker>();
    worker->db = std::make_unique<Database>(path, kFlags, kBusyTimeoutMs);
    guardQueryConnection(*worker->db);
    worker->clearInterrupt = std::make_unique<Statement>(worker->db->handle(), "SELECT 1");
    m_workers.push_back(std::move(worker));
  }
  for (auto& worker : m_workers) {
    worker->thread = std::thread([this, w = worker.get()] { workerLoop(*w); });
  }
  m_watchdog = std::thread([this] { watchdogLoop(); });
}

QueryPool::~QueryPool() {
  std::deque<std::shared_ptr<Task>> abandoned;
  {
    std::lock_guard lock(m_mutex);
    m_stopping = true;
    for (auto& worker : m_workers) {
      if (worker->running) sqlite3_interrupt(worker->db->handle());
    }
    abandoned.swap(m_queue);
  }
  for (auto& task : abandoned) task->finish(fail("query_busy", "the store is shutting down"));
  m_taskReady.notify_all();
  m_watchdogWake.notify_all();
  for (auto& worker : m_workers) worker->thread.join();
  m_watchdog.join();
}

QueryOutcome QueryPool::run(const std::string& sql, const QueryLimits& limits) {
  auto task = std::make_shared<Task>();
  task->sql = sql;
  task->limits = limits;
  task->deadline = QueryClock::now() + seconds(limits.maxSeconds);
  {
    std::lock_guard lock(m_mutex);
    const int idle = static_cast<int>(m_workers.size()) - m_busy;
    const int waiting = static_cast<int>(m_queue.size());
    if (m_stopping || waiting - idle >= m_config.maxQueued) {
      return fail("query_busy",
                  "all " + std::to_string(m_workers.size()) + " query workers are busy and " +
                      std::to_string(m_config.maxQueued) + " queries wait already; retry later");
    }
    m_queue.push_back(task);
  }
  m_taskReady.notify_one();
  std::unique_lock lock(task->mutex);
  if (!task->done.wait_until(lock, task->deadline + kCallerGrace, [&] { return task->finished; })) {
    return timeout(limits);  // the worker ignores the interrupt for now; it stays busy
  }
  return task->outcome;
}

void QueryPool::workerLoop(Worker& worker) {
  // best effort (Linux: the nice value is per thread); a refusal leaves the default priority
  static_cast<void>(::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kWorkerNice));
  for (;;) {
    std::shared_ptr<Task> task;
    {
      std::unique_lock lock(m_mutex);
      m_taskReady.wait(lock, [&] { return m_stopping || !m_queue.empty(); });
      if (m_stopping) return;
      task = std::move(m_queue.front());
      m_queue.pop_front();
      worker.running = true;
      worker.interrupted = false;
      worker.deadline = task->deadline;
      ++m_busy;
    }
    m_watchdogWake.notify_one();
    QueryOutcome outcome =
        QueryClock::now() >= task->deadline
            ? timeout(task->limits)
            : runReadOnlyQuery(*worker.db, task->sql, task->limits, task->deadline);
    {
      std::lock_guard lock(m_mutex);
      worker.running = false;
      --m_busy;
    }
    try {  // the watchdog has let go of this worker: clear any interrupt it left behind
      while (worker.clearInterrupt->step()) {
      }
    } catch (const StoreError&) {
      // a failed step has still started, and so cleared the flag
    }
    sqlite3_reset(worker.clearInterrupt->handle());
    task->finish(std::move(outcome));
  }
}

void QueryPool::watchdogLoop() {
  std::unique_lock lock(m_mutex);
  while (!m_stopping) {
    auto next = QueryClock::time_point::max();
    const auto now = QueryClock::now();
    for (auto& worker : m_workers) {
      if (!worker->running || worker->interrupted) continue;
      if (worker->deadline <= now) {
        sqlite3_interrupt(worker->db->handle());
        worker->interrupted = true;
      } else {
        next = std::min(next, worker->deadline);
      }
    }
    if (next == QueryClock::time_point::max()) {
      m_watchdogWake.wait(lock);
    } else {
      m_watchdogWake.wait_until(lock, next);
    }
  }
}

}  // namespace granular::schema::detail
