#pragma once
/// Result of the force_profile statistic: the mean normal contact force per depth slab.

#include <cstddef>
#include <optional>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::schema {

/// Mean f_n = |F_n| / F̄ of the pp/pf contacts whose contact point lies in each horizontal slab
/// of width slabWidth counted from the base level, F̄ the mean |F_n| of all pp/pf contacts (the
/// mean_force of pfn); with the standard error of each slab's mean. Under gravity the profile
/// grows with depth below the free surface (Janssen screening in the cylinder).
struct ForceProfile {
  std::vector<double> z;            ///< slab centres [d]
  std::vector<double> fMean;        ///< mean f_n of the slab (NaN for an empty slab)
  std::vector<double> fStderr;      ///< sample standard deviation / sqrt(n) (NaN for n < 2)
  std::vector<std::size_t> counts;  ///< contacts in the slab
  double slabWidth = 0.0;           ///< Δz [d]
  double meanForce = kNotANumber;   ///< F̄ [m g]
};

/// The registered name of the statistic ("force_profile").
inline constexpr const char* kForceProfileName = "force_profile";

/// The slot of force_profile in a Statistics.
inline std::optional<ForceProfile>& forceProfileIn(Statistics& stats) {
  return stats.extension<ForceProfile>(kForceProfileName);
}

/// The slot of force_profile in a Statistics (empty when absent).
inline const std::optional<ForceProfile>& forceProfileIn(const Statistics& stats) {
  return stats.extension<ForceProfile>(kForceProfileName);
}

}  // namespace granular::schema
