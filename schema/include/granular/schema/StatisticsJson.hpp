#pragma once
/// JSON mapping of the statistics types (Statistics.hpp) with the names of the job results.
/// Non-finite numbers are written as null and read back as NaN. Each statistic's mapping is its
/// registry entry (StatisticJson.hpp); the fields are listed in the .cpp next to each mapping.

#include <boost/json.hpp>

#include "granular/schema/Statistics.hpp"

namespace granular::schema {

/// The job-results "packing" block: n, phi_bulk, z_mean, z_mean_no_rattlers, height, contacts,
/// wall_contacts, coulomb_fraction, rattler_fraction, bulk_z [min, max], bulk_particles,
/// bulk_contacts; when runFacts is not empty (the worker's settled, settle_criterion, time,
/// frozen), those follow, and then mean_overlap and max_overlap; the same when runFacts is empty
/// and scalars.run is set (its fields).
boost::json::object toJson(const PackingScalars& scalars, const boost::json::object& runFacts = {});

/// Inverse of toJson(const PackingScalars&, ...); the run facts are read into run when the
/// block has "settled". Throws
/// std::invalid_argument naming the field on a wrong shape.
PackingScalars packingScalarsFromJson(const boost::json::object& packing);

/// The job-results "statistics" block: every registered statistic present in stats, in the
/// order of StatisticList.hpp.
boost::json::object statisticsBlockToJson(const Statistics& stats);

/// {"packing": toJson(stats.packing), "statistics": statisticsBlockToJson(stats)}.
boost::json::value toJson(const Statistics& stats);

/// Inverse of toJson(const Statistics&): accepts an object with "packing" and/or "statistics"
/// (a whole job-results object works too; other keys are ignored). Throws
/// std::invalid_argument naming the field on a wrong shape.
Statistics statisticsFromJson(const boost::json::value& json);

/// A study aggregate, nested by the dotted keys: {"samples": n, "packing": {"phi_bulk":
/// {"mean", "stderr", "n"}}, "pfn": {"f": [...], "p": {"mean": [...], "stderr": [...],
/// "n": [...]}, "fit": {"beta": {"mean", "stderr", "n"}}}, ...}.
boost::json::value toJson(const StatisticsAggregate& aggregate);

/// A field of the seed aggregate: a Scalar {"mean", "stderr", "n"} (non-finite mean and absent
/// standard error null), a Series {"mean": [...], "stderr": [...], "n"}, a text, a list, an
/// object (in order) or null.
boost::json::value toJson(const AggregatedField& field);

/// {"parameter": "mu", "values": [...], "aggregates": [toJson(aggregate), ...]}.
boost::json::value toJson(const ParameterSweep& sweep);

}  // namespace granular::schema
