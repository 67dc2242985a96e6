#pragma once
/// JSON mapping of JobSpec (the fields of one job): strict parsing and the canonical form.

#include <boost/json/value.hpp>
#include <string>

#include "granular/schema/JobSpec.hpp"
#include "granular/schema/NumberText.hpp"

namespace granular::schema {

/// Parses one job's fields from a JSON object. Unknown fields, wrong types, non-finite or
/// out-of-range values throw ConfigError naming the field (dotted path, e.g. "settle.max_time").
/// The returned spec is resolved (derived defaults filled in) and validated.
JobSpec jobSpecFromJson(const boost::json::value& value);

/// Parses JSON text (a whole document) into a spec; a syntax error becomes ConfigError with
/// field "" and a message that gives the position, never the parser's internal text.
JobSpec jobSpecFromJsonText(const std::string& text);

/// The canonical parameters of a resolved spec: every field, keys sorted, numbers in their
/// shortest round-trip form (0.64, not 6.4E-1), no spaces. Equal specs give equal strings;
/// the job identity hashes this string and the engine version. `engine` is written only when
/// it is not the default "granular" (identities of jobs made before the field are unchanged).
std::string canonicalJson(const JobSpec& resolved);

/// The canonical parameters as a JSON value (for the `params` block of results).
boost::json::value toJson(const JobSpec& resolved);

}  // namespace granular::schema
