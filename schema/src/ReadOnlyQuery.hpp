#pragma once
/// The guarded SELECT behind /v1/query (see Store::readOnlyQuery): the guards of one
/// connection (runReadOnlyQuery) and the pool of query workers that runs them off the
/// caller's thread under a wall-clock watchdog (QueryPool).

#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "Sqlite.hpp"
#include "granular/schema/Store.hpp"

namespace granular::schema::detail {

using QueryClock = std::chrono::steady_clock;

/// Prepares `db` (a read-only connection owned by one query worker) for untrusted SQL: the
/// per-connection limits on value length, columns, function arguments, LIKE patterns and
/// attached databases, a bounded page cache and temporary storage on disk.
void guardQueryConnection(Database& db);

/// Runs `sql` on `db` (a connection prepared by guardQueryConnection) under an authorizer that
/// permits reading only and calling only the functions of queryFunctionAllowList(), a progress
/// handler that stops it at `deadline`, the row limit and the result-size limit of `limits`.
/// Never throws for bad SQL: the outcome carries the error.
QueryOutcome runReadOnlyQuery(Database& db, const std::string& sql, const QueryLimits& limits,
                              QueryClock::time_point deadline);

/// The SQL functions a query may call, sorted, comma-separated (for error messages and docs).
const std::string& queryFunctionAllowList();

/// A fixed set of query workers, each with its own read-only connection, fed by a bounded
/// queue, and a watchdog thread that calls sqlite3_interrupt on a worker's connection once its
/// query passes its deadline. The caller of run() waits for the outcome at most until the
/// deadline plus a short grace, so that its thread is back within the time limit even if some
/// C function inside SQLite ignores the interrupt; the worker stays counted as busy until the
/// query really ends, so the pool never runs more than `workers` queries at once.
class QueryPool {
 public:
  /// Opens `config.workers` read-only connections on `path` and starts the threads.
  QueryPool(const std::string& path, const QueryPoolConfig& config);
  /// Interrupts running queries, fails queued ones, joins the threads.
  ~QueryPool();
  QueryPool(const QueryPool&) = delete;
  QueryPool& operator=(const QueryPool&) = delete;

  /// Runs one query: "query_busy" at once when all workers are busy and the queue is full,
  /// "query_timeout" when the deadline (now + limits.maxSeconds, waiting in the queue
  /// included) passes first.
  QueryOutcome run(const std::string& sql, const QueryLimits& limits);

 private:
  struct Task;
  struct Worker;
  void workerLoop(Worker& worker);
  void watchdogLoop();

  QueryPoolConfig m_config;
  std::mutex m_mutex;
  std::condition_variable m_taskReady;
  std::condition_variable m_watchdogWake;
  std::deque<std::shared_ptr<Task>> m_queue;
  std::vector<std::unique_ptr<Worker>> m_workers;
  int m_busy = 0;  ///< workers running a query (a timed-out one still counts until it ends)
  bool m_stopping = false;
  std::thread m_watchdog;
};

}  // namespace granular::schema::detail
