#pragma once
/// The JSON half of a registered statistic (see StatisticList.hpp): how its result is written
/// into and read from the job results' "statistics" block.

#include <boost/json.hpp>
#include <vector>

#include "granular/schema/StatisticList.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::schema {

/// The JSON mapping of one statistic.
struct StatisticJsonEntry {
  const char* name;  ///< its key in the "statistics" block
  /// Adds block[name] when stats holds the statistic.
  void (*write)(const Statistics& stats, boost::json::object& block);
  /// Sets the statistic in stats when block has the key; throws std::invalid_argument naming
  /// the field on a wrong shape.
  void (*read)(const boost::json::object& block, Statistics& stats);
};

#define GRANULAR_DECLARE_STATISTIC_JSON(id, half) const StatisticJsonEntry& id##half();
GRANULAR_STATISTICS(GRANULAR_DECLARE_STATISTIC_JSON, Json)
#undef GRANULAR_DECLARE_STATISTIC_JSON

/// Every registered statistic's JSON mapping, in the order of StatisticList.hpp.
const std::vector<const StatisticJsonEntry*>& statisticJsonEntries();

/// Building blocks of the mappings (null for NaN, counts as unsigned integers; readers name the
/// field on a wrong shape and read a missing key as NaN, 0 or empty).
namespace json_fields {
boost::json::value number(double v);
boost::json::array numbers(const std::vector<double>& v);
boost::json::array counts(const std::vector<std::size_t>& v);
[[noreturn]] void badField(const std::string& field, const char* what);
const boost::json::object& objectAt(const boost::json::value& v, const std::string& field);
double numberOr(const boost::json::object& o, const char* key, const std::string& where,
                double fallback = kNotANumber);
std::size_t countOr(const boost::json::object& o, const char* key, const std::string& where);
std::vector<double> numbersAt(const boost::json::object& o, const char* key,
                              const std::string& where);
std::vector<std::size_t> countsAt(const boost::json::object& o, const char* key,
                                  const std::string& where);
std::string stringOr(const boost::json::object& o, const char* key);
}  // namespace json_fields

}  // namespace granular::schema
