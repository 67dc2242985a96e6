#pragma once
/// Pair statistics of contact points: the force–force correlation F(r) (seed Eq. 4) and the
/// radial distribution function g(r) of the contact points (seed Fig. 12), in one cell-list pass.

#include <vector>

#include "granular/analysis/Analysis.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// Contact points inside a bulk region with their normalised forces (structure of arrays).
struct ContactPoints {
  std::vector<double> x, y, z;  ///< contact point [d]
  std::vector<double> fn, ft;   ///< normalised normal and tangential forces
};

/// Result of pairStatistics(); a member is empty when it was not asked for.
struct PairStatistics {
  std::optional<schema::ForceCorrelation> forceCorrelation;
  std::optional<schema::ContactRdf> contactRdf;
};

/// F(r) and g(r) of points that all lie inside region (callers pass bulk contacts), bins of
/// width dr on [0, rMax). Pairs are found with a cell list (cells >= rMax / 2, minimum image in
/// periodic x and y), never by an O(M^2) loop. F(r) = sum_pairs f_i f_j / pairs per bin.
/// g(r) is edge-corrected: g_k = 2 n_k / (rho sum_i V_k(i)), rho = M / region volume and V_k(i)
/// the part of shell k around point i inside the region (exact for the periodic slab, by
/// quadrature over the sphere for the cylinder). OpenMP-parallel over cells (static schedule:
/// deterministic for a given thread count). Throws std::invalid_argument if rMax exceeds half a
/// periodic length.
PairStatistics pairStatistics(const ContactPoints& points, const BulkRegion& region, double rMax,
                              double dr, bool wantCorrelation, bool wantRdf);

}  // namespace granular::analysis
