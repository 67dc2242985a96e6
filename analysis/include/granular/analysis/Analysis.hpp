#pragma once
/// analyse(): every registered statistic of a Packing (Statistic.hpp), and the building blocks
/// they share (bulk region, depth-normalised forces) for callers and tests that need them.

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "granular/analysis/AnalysisConfig.hpp"
#include "granular/schema/Packing.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// Wall-clock seconds spent on each statistic by one analyse() call, in the order computed.
/// Names: "setup" (indexing, profile, bulk region, force normalisation), "packing_scalars",
/// then the names of the timed statistics computed (F(r) and g(r) share one pass, timed under
/// the first of them).
struct AnalysisTimings {
  std::vector<std::pair<std::string, double>> seconds;
  /// Sum of all entries.
  double total() const;
};

/// The bulk of a packing: away from the base, the free surface and (cylinder) the wall.
/// zBase is the flat base plane (cell.baseZ) or, for a rough base, its top (cell.roughBaseTop);
/// zTop is the free surface, the highest z where phi(z) >= surfacePhiFraction x median phi
/// (median over profile bins with phi > 0.05), linearly interpolated between bin centres.
struct BulkRegion {
  schema::SceneKind scene = schema::SceneKind::PeriodicFlat;
  double zBase = 0.0;   ///< base level [d]
  double zTop = 0.0;    ///< free surface [d]
  double zMin = 0.0;    ///< zBase + bulkMarginBase
  double zMax = 0.0;    ///< zTop - bulkMarginTop
  double radius = 0.0;  ///< cylinder: D/2 - bulkMarginWall; periodic: unused
  double lx = 0.0;      ///< periodic length in x (0 for the cylinder)
  double ly = 0.0;      ///< periodic length in y (0 for the cylinder)
  double x0 = 0.0;      ///< periodic cell origin in x (smallest particle centre x)
  double y0 = 0.0;      ///< periodic cell origin in y (smallest particle centre y)

  /// True for the periodic scenes (minimum image in x and y).
  bool periodic() const;
  /// Horizontal area of the bulk: lx ly, or pi radius^2 [d^2].
  double crossSection() const;
  /// crossSection() (zMax - zMin), 0 when the bulk is empty [d^3].
  double volume() const;
  /// Whether a point (contact point or particle centre) lies in the bulk.
  bool contains(const schema::Vec3& point) const;
};

/// Packing-fraction profile phi(z) from cell.baseZ to the highest sphere top, bins of width
/// binWidth: each sphere's exact volume inside each slab, over the slab volume (lx ly Δz, or
/// pi D^2/4 Δz). Frozen particles are included. Throws std::invalid_argument on a bad cell.
schema::PhiProfile phiProfile(const schema::Packing& packing, double binWidth);

/// The bulk region of a packing under the margins of config (see BulkRegion).
BulkRegion bulkRegion(const schema::Packing& packing, const AnalysisConfig& config);

/// Normalised forces of one set of contacts (indices into Packing::contacts).
struct NormalisedForces {
  std::vector<std::size_t> contact;  ///< index into Packing::contacts
  std::vector<double> fn;            ///< |F_n| / F̄_n (slab mean or set mean)
  std::vector<double> ft;            ///< |F_t| / F̄_t (0 where F̄_t = 0)
  std::vector<char> bulk;            ///< contact point inside the bulk region
  double meanFn = 0.0;               ///< mean |F_n| of the set [m g]
  double meanFt = 0.0;               ///< mean |F_t| of the set [m g]
  std::string normalisation;         ///< "depth" or "global"
};

/// Which contacts a normalised set holds.
enum class ContactSet {
  ParticleParticle,         ///< pp and pf contacts (the bulk statistics)
  ParticleParticlePartial,  ///< pp and pf contacts with |F_n| >= m g (the partial set)
  Base,                     ///< pw contacts with the flat base, and pf contacts (rough base)
  CylinderWall              ///< pw contacts with the cylinder wall
};

/// Depth normalisation (seed section II): for the pp/pf sets of a periodic scene,
/// f = F / F̄(z) with F̄(z) the mean force of the set's contacts whose contact point lies in the
/// same horizontal slab of width config.slabWidth (slabs counted from the base level);
/// for a cylinder, and for the base and wall sets, f = F / F̄ with F̄ the mean of the set.
/// The partial set drops |F_n| < m g (particleMass gravity) before taking the means.
NormalisedForces normalisedForces(const schema::Packing& packing, const AnalysisConfig& config,
                                  const BulkRegion& region, ContactSet set);

/// The packing scalars and every registered statistic asked for in config.compute, in the order
/// of the registry (schema/StatisticList.hpp).
/// Throws std::invalid_argument on a bad config or an inconsistent packing (a contact naming a
/// particle that does not exist, a periodic cell without lengths, rMax beyond half the box).
schema::Statistics analyse(const schema::Packing& packing, const AnalysisConfig& config = {},
                           AnalysisTimings* timings = nullptr);

}  // namespace granular::analysis
