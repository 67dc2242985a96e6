#pragma once
/// JSON mapping of the statistics types (Statistics.hpp) with the names of DESIGN §5.
/// Non-finite numbers are written as null and read back as NaN. Extra fields beyond §5 are
/// documented in the .cpp next to each mapping.

#include <boost/json.hpp>

#include "granular/schema/Statistics.hpp"

namespace granular::schema {

/// The analysis part of the job-results "packing" block: n, phi_bulk, z_mean,
/// z_mean_no_rattlers, height, contacts, wall_contacts, coulomb_fraction (§5) and the extras
/// rattler_fraction, bulk_z [min, max], bulk_particles, bulk_contacts.
boost::json::object toJson(const PackingScalars& scalars);

/// The job-results "statistics" block: pfn, pfn_partial, pft, pfn_base, pfn_wall,
/// force_correlation, contact_rdf, contact_angles, networks, phi_profile (those present).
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

/// {"parameter": "mu", "values": [...], "aggregates": [toJson(aggregate), ...]}.
boost::json::value toJson(const ParameterSweep& sweep);

}  // namespace granular::schema
