#pragma once
/// The guarded SELECT behind /v1/query (see Store::readOnlyQuery).

#include <string>

#include "Sqlite.hpp"
#include "granular/schema/Store.hpp"

namespace granular::schema::detail {

/// Runs `sql` on `db` (a read-only connection) under an authorizer that permits reading only,
/// a progress handler enforcing `limits.maxSeconds` and the row limit. Never throws for bad SQL:
/// the outcome carries the error.
QueryOutcome runReadOnlyQuery(Database& db, const std::string& sql, const QueryLimits& limits);

}  // namespace granular::schema::detail
