#include "Sqlite.hpp"

#include <cerrno>

namespace granular::schema {

bool StoreError::diskFull() const noexcept {
  return (m_code & 0xff) == SQLITE_FULL || m_systemError == ENOSPC || m_systemError == EDQUOT;
}

}  // namespace granular::schema

namespace granular::schema::detail {

void check(sqlite3* db, int rc, const char* what) {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  std::string message = what;
  message += ": ";
  message += db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw StoreError(rc, message, db != nullptr ? sqlite3_system_errno(db) : 0);
}

Statement::Statement(sqlite3* db, std::string_view sql) : m_db(db) {
  const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &m_stmt, nullptr);
  check(db, rc, "prepare");
}

Statement::~Statement() { sqlite3_finalize(m_stmt); }

void Statement::bind(int index, double value) {
  check(m_db, sqlite3_bind_double(m_stmt, index, value), "bind");
}
void Statement::bind(int index, std::int64_t value) {
  check(m_db, sqlite3_bind_int64(m_stmt, index, value), "bind");
}
void Statement::bind(int index, std::string_view text) {
  check(m_db,
        sqlite3_bind_text64(m_stmt, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
        "bind");
}
void Statement::bindNull(int index) { check(m_db, sqlite3_bind_null(m_stmt, index), "bind"); }
void Statement::bind(int index, const std::optional<double>& value) {
  if (value) {
    bind(index, *value);
  } else {
    bindNull(index);
  }
}

void Statement::bind(int index, const std::optional<std::int64_t>& value) {
  if (value) {
    bind(index, *value);
  } else {
    bindNull(index);
  }
}

bool Statement::step() {
  const int rc = sqlite3_step(m_stmt);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  check(m_db, rc, "step");
  return false;
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() {
  sqlite3_reset(m_stmt);  // returns the last step's error, already reported by step()
  check(m_db, sqlite3_clear_bindings(m_stmt), "clear bindings");
}

bool Statement::isNull(int column) const {
  return sqlite3_column_type(m_stmt, column) == SQLITE_NULL;
}
double Statement::columnDouble(int column) const { return sqlite3_column_double(m_stmt, column); }
std::int64_t Statement::columnInt(int column) const { return sqlite3_column_int64(m_stmt, column); }
std::string Statement::columnText(int column) const { return std::string(columnTextView(column)); }
std::string_view Statement::columnTextView(int column) const {
  const auto* text = sqlite3_column_text(m_stmt, column);
  if (text == nullptr) return {};
  return {reinterpret_cast<const char*>(text),
          static_cast<std::size_t>(sqlite3_column_bytes(m_stmt, column))};
}
std::optional<double> Statement::columnOptionalDouble(int column) const {
  if (isNull(column)) return std::nullopt;
  return columnDouble(column);
}

Database::Database(const std::string& path, int flags, int busyTimeoutMs) {
  const int rc = sqlite3_open_v2(path.c_str(), &m_db, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string message =
        "open " + path + ": " + (m_db != nullptr ? sqlite3_errmsg(m_db) : sqlite3_errstr(rc));
    sqlite3_close_v2(m_db);
    m_db = nullptr;
    throw StoreError(rc, message);
  }
  check(m_db, sqlite3_extended_result_codes(m_db, 1), "extended result codes");
  check(m_db, sqlite3_busy_timeout(m_db, busyTimeoutMs), "busy timeout");
  exec("PRAGMA foreign_keys = ON");
}

Database::~Database() {
  m_cache.clear();
  sqlite3_close_v2(m_db);
}

void Database::exec(const char* sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(m_db, sql, nullptr, nullptr, &error);
  if (rc != SQLITE_OK) {
    std::string message = std::string("exec: ") + (error != nullptr ? error : sqlite3_errstr(rc));
    sqlite3_free(error);
    throw StoreError(rc, message, sqlite3_system_errno(m_db));
  }
}

StatementGuard Database::prepare(const char* sql) {
  auto& slot = m_cache[sql];
  if (!slot) {
    slot = std::make_unique<Statement>(m_db, sql);
  } else {
    slot->reset();
  }
  return StatementGuard(*slot);
}

int Database::userVersion() {
  auto s = prepare("PRAGMA user_version");
  return s->step() ? static_cast<int>(s->columnInt(0)) : 0;
}

Transaction::Transaction(Database& db) : m_db(db) { m_db.exec("BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (!m_done) sqlite3_exec(m_db.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  m_db.exec("COMMIT");
  m_done = true;
}

}  // namespace granular::schema::detail
