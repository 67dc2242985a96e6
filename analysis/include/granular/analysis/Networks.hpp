#pragma once
/// Contact-network statistics: P(theta) of the bond directions (seed Figs. 7, 8), the strong and
/// weak networks vs f_cut (seed Fig. 9) and the f_n > f_cut sub-network (seed Fig. 11).

#include <cstddef>
#include <vector>

#include "granular/schema/Packing.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// One bond of the contact network: particle indices (into Packing::particles) and its f_n.
struct Bond {
  std::size_t i = 0;
  std::size_t j = 0;
  double fn = 0.0;
};

/// Angle between a line of centres and the vertical, theta = acos(|n_z| / |n|) in [0, 90] deg.
double verticalAngleDeg(const schema::Vec3& lineOfCentres);

/// P(theta) as a density per degree on bins of width binWidthDeg (must divide 90), for every
/// direction and for those with fn > fcut. directions and fn have the same length.
schema::ContactAngles contactAngles(const std::vector<schema::Vec3>& directions,
                                    const std::vector<double>& fn, double fcut, double binWidthDeg);

/// For each threshold in fcutGrid: the fraction of bonds with fn > fcut and of sum fn they
/// carry (and 1 minus each); the sub-network of those bonds: mean bonds per particle having at
/// least one (2 B / n; exactly 1 when only isolated pairs remain) and its connected components
/// (union-find: count, mean size n / count, largest). One sweep over the bonds sorted by fn,
/// adding bonds as the threshold falls. particleCount bounds the particle indices.
schema::ForceNetworks forceNetworks(const std::vector<Bond>& bonds, std::size_t particleCount,
                                    const std::vector<double>& fcutGrid);

}  // namespace granular::analysis
