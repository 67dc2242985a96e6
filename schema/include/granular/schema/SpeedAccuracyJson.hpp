#pragma once
/// JSON mapping of the stability map (SpeedAccuracy.hpp) in two spellings: the served one, with
/// JSON numbers (non-finite as null, an infinite energy growth as "inf"), and the stored one,
/// with every double as its shortest round-trip decimal text ("0.875", "nan", "inf"), so that
/// a map written by a probe job and read back by the daemon has the same bits whatever JSON
/// parser lies between.

#include <boost/json/value.hpp>
#include <string>

#include "granular/schema/SpeedAccuracy.hpp"

namespace granular::schema {

/// How a mapping writes doubles.
enum class NumberSpelling {
  Json,  ///< JSON numbers; NaN as null, an infinite energy growth as "inf"
  Exact  ///< strings of std::to_chars (shortest round trip), "nan", "inf", "-inf"
};

/// {"dt_fraction_of", "energy_threshold", "periods", "overlap_bound", "laws": [{"law", "kn",
/// "dt_unit", "reference_overlap", "impact_speed", "boundaries": [...], "points": [...]}]}.
boost::json::value stabilityMapToJson(const StabilityMap& map,
                                      NumberSpelling spelling = NumberSpelling::Json);

/// Inverse of stabilityMapToJson in either spelling. Throws std::invalid_argument naming the
/// field on a wrong shape.
StabilityMap stabilityMapFromJson(const boost::json::value& value);

/// A double in the Exact spelling, and back (a JSON number is accepted too; null reads NaN).
/// Throws std::invalid_argument naming `field` on anything else.
boost::json::value exactNumber(double value);
double exactNumberFrom(const boost::json::value& value, const std::string& field);

}  // namespace granular::schema
