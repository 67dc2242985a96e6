#include "ReadOnlyQuery.hpp"

#include <boost/json.hpp>
#include <chrono>
#include <cmath>

#include "granular/schema/JobSpecJson.hpp"

namespace granular::schema::detail {

namespace {

constexpr int kProgressInstructions = 1000;     ///< VM steps between deadline checks
constexpr int kMaxValueBytes = 1 << 20;          ///< longest string or blob a query may build
constexpr int kMaxCompoundSelect = 50;

/// Allows reading tables, calling functions and recursive CTEs; denies everything else
/// (writes, PRAGMA, ATTACH, transactions, schema changes).
int authorize(void*, int action, const char*, const char*, const char*, const char*) {
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_FUNCTION:
    case SQLITE_RECURSIVE:
      return SQLITE_OK;
    default:
      return SQLITE_DENY;
  }
}

struct Deadline {
  std::chrono::steady_clock::time_point at;
};

int checkDeadline(void* data) {
  return std::chrono::steady_clock::now() > static_cast<Deadline*>(data)->at ? 1 : 0;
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

}  // namespace

QueryOutcome runReadOnlyQuery(Database& database, const std::string& sql,
                              const QueryLimits& limits) {
  if (sql.size() > limits.maxSqlBytes) {
    return fail("invalid_sql", "the SQL text is longer than " +
                                   std::to_string(limits.maxSqlBytes) + " bytes");
  }
  sqlite3* db = database.handle();
  sqlite3_limit(db, SQLITE_LIMIT_LENGTH, kMaxValueBytes);
  sqlite3_limit(db, SQLITE_LIMIT_COMPOUND_SELECT, kMaxCompoundSelect);
  sqlite3_limit(db, SQLITE_LIMIT_ATTACHED, 0);
  Deadline deadline{std::chrono::steady_clock::now() +
                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(limits.maxSeconds))};
  GuardScope guard{db};
  sqlite3_set_authorizer(db, authorize, nullptr);
  sqlite3_progress_handler(db, kProgressInstructions, checkDeadline, &deadline);

  sqlite3_stmt* raw = nullptr;
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
  std::unique_ptr<sqlite3_stmt, int (*)(sqlite3_stmt*)> stmt(raw, sqlite3_finalize);
  if (rc == SQLITE_AUTH || (rc & 0xff) == SQLITE_AUTH) {
    return fail("forbidden_sql", "only read-only SELECT statements are allowed");
  }
  if (rc != SQLITE_OK) return fail("invalid_sql", sqlite3_errmsg(db));
  if (!stmt) return fail("invalid_sql", "the SQL text holds no statement");
  if (!onlyWhitespaceOrSemicolons(tail)) {
    return fail("invalid_sql", "exactly one statement is allowed");
  }
  if (sqlite3_stmt_readonly(stmt.get()) == 0) {
    return fail("forbidden_sql", "only read-only SELECT statements are allowed");
  }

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
      if ((step & 0xff) == SQLITE_INTERRUPT) {
        return fail("query_timeout", "the query ran longer than the limit of " +
                                         formatNumber(limits.maxSeconds) + " s");
      }
      if ((step & 0xff) == SQLITE_AUTH) {
        return fail("forbidden_sql", "only read-only SELECT statements are allowed");
      }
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
    }
    rows += ']';
    ++out.rowCount;
  }
  rows += ']';
  out.rowsJson = std::move(rows);
  return out;
}

}  // namespace granular::schema::detail
