#pragma once
/// The one JSON mapping of JobResult (result.json):
///   {"state": "succeeded", "params": {...}, "warnings": ["..."], "packing": {...},
///    "run": {..., "model": {...}}, "statistics": {...}}
///   {"state": "failed", "params": {...}, "error": {"code", "message", "step"?, "particle"?}}
/// params is the canonical spec (JobSpecJson), the packing scalars and the statistics are
/// mapped by StatisticsJson.

#include <boost/json/object.hpp>
#include <boost/json/value.hpp>
#include <string>

#include "granular/schema/JobResult.hpp"

namespace granular::schema {

/// The result as a JSON object, keys in the order above.
boost::json::object toJson(const JobResult& result);

/// The result as the text of result.json (Boost.JSON's serializer, as result files have
/// always been written).
std::string jobResultText(const JobResult& result);

/// Reads result.json's value. A state other than "succeeded" reads as failed (without an error
/// object: code "run_failed"). Throws std::runtime_error naming the field on a wrong shape
/// (ConfigError for bad params). A result without "warnings" reads with none.
JobResult jobResultFromJson(const boost::json::value& value);

}  // namespace granular::schema
