#pragma once
/// What a job's results should be read with care for: warnings in words, computed from the
/// statistics of a packing (the job results' "warnings" list).

#include <cstddef>
#include <string>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// Fewer mobile particles than this centred in the bulk make the bulk scalars (phi_bulk,
/// z_mean, rattler_fraction) unreliable: a bulk region a few particles across is dominated by
/// its boundaries.
inline constexpr std::size_t kMinReliableBulkParticles = 100;

/// The warnings of one packing's statistics, in this order:
///   "bulk region is empty: phi_bulk, z_mean and the bulk statistics are null"
///   "bulk holds 6 particles (fewer than 100): phi_bulk and z_mean unreliable"
///   "pfn fit skipped: 35 samples in the fit range, at least 100 needed" (each P(f) present)
///   "pfn fit did not converge (solver status 5)"
///   and, for a frictionless packing (mu = 0) whose bulk has fewer than 6 contacts a particle
///   without its rattlers (kIsostaticFrictionless),
///   "frictionless and below isostatic: z_mean_no_rattlers 5.87 < 6, ..."
std::vector<std::string> statisticsWarnings(const schema::Statistics& stats, double mu);

/// The contacts a particle of a rigid frictionless sphere packing has, rattlers aside: 2 x 3
/// degrees of freedom. A mu = 0 pile with fewer is still rearranging (it was stopped in an
/// avalanche).
inline constexpr double kIsostaticFrictionless = 6.0;

}  // namespace granular::analysis
