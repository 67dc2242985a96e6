#pragma once
/// A thin RAII layer over the SQLite C API (after SQLiteCpp): every return code is checked and
/// turned into StoreError; statements bind parameters only, never splice values into SQL.

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "granular/schema/Store.hpp"

namespace granular::schema::detail {

/// Throws StoreError with the SQLite message when `rc` is not one of the accepted codes.
void check(sqlite3* db, int rc, const char* what);

/// A prepared statement. Bind indexes are 1-based as in SQLite; columns 0-based.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int index, double value);
  void bind(int index, std::int64_t value);
  void bind(int index, int value) { bind(index, static_cast<std::int64_t>(value)); }
  void bind(int index, std::string_view text);
  void bindNull(int index);
  /// Binds `value` or NULL.
  void bind(int index, const std::optional<double>& value);
  /// Binds `value` or NULL.
  void bind(int index, const std::optional<std::int64_t>& value);

  /// Steps once: true while a row is available, false when done. Throws on any error.
  bool step();
  /// Steps a statement that returns no rows.
  void run();
  /// Resets the statement and clears its bindings, ready for reuse.
  void reset();

  bool isNull(int column) const;
  double columnDouble(int column) const;
  std::int64_t columnInt(int column) const;
  std::string columnText(int column) const;
  std::optional<double> columnOptionalDouble(int column) const;
  std::string_view columnTextView(int column) const;

  sqlite3_stmt* handle() const { return m_stmt; }

 private:
  sqlite3* m_db;
  sqlite3_stmt* m_stmt = nullptr;
};

/// A cached statement borrowed from a Database: reset (and its bindings cleared) when the
/// guard goes out of scope, so that no read transaction is left open by accident.
class StatementGuard {
 public:
  explicit StatementGuard(Statement& statement) : m_statement(&statement) {}
  ~StatementGuard() { sqlite3_reset(m_statement->handle()); }
  StatementGuard(const StatementGuard&) = delete;
  StatementGuard& operator=(const StatementGuard&) = delete;
  Statement* operator->() const { return m_statement; }
  Statement& operator*() const { return *m_statement; }

 private:
  Statement* m_statement;
};

/// One SQLite connection with a cache of prepared statements.
class Database {
 public:
  /// Opens `path` with `flags` (SQLITE_OPEN_*), sets the busy timeout and enables foreign keys.
  Database(const std::string& path, int flags, int busyTimeoutMs);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  /// Runs SQL text without parameters (schema, pragmas); throws on error.
  void exec(const char* sql);
  /// A cached prepared statement for `sql` (a string literal), reset and ready to bind.
  StatementGuard prepare(const char* sql);
  /// The PRAGMA user_version of the database.
  int userVersion();
  sqlite3* handle() const { return m_db; }

 private:
  sqlite3* m_db = nullptr;
  std::unordered_map<const char*, std::unique_ptr<Statement>> m_cache;
};

/// RAII transaction: BEGIN IMMEDIATE on construction, ROLLBACK in the destructor unless
/// commit() was called.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& m_db;
  bool m_done = false;
};

}  // namespace granular::schema::detail
