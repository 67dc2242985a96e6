#pragma once
/// The SQL migrations compiled into the store (generated from schema/sql/*.sql).

#include <vector>

namespace granular::schema::detail {

/// One migration: its file name ("0001_initial.sql") and its SQL text. Migration k (1-based,
/// in file-name order) takes the database from user_version k-1 to k.
struct Migration {
  const char* name;
  const char* sql;
};

/// Every migration in order.
const std::vector<Migration>& migrations();

}  // namespace granular::schema::detail
