#include "granular/analysis/Analysis.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "Geometry.hpp"
#include "granular/analysis/PairStatistics.hpp"
#include "granular/analysis/Statistic.hpp"
#include "granular/analysis/statistics/PackingScalars.hpp"

namespace granular::analysis {

using schema::ContactKind;
using schema::Packing;
using schema::SceneKind;
using schema::Vec3;
using schema::WallKind;

double AnalysisTimings::total() const {
  double sum = 0.0;
  for (const auto& entry : seconds) sum += entry.second;
  return sum;
}

bool BulkRegion::periodic() const { return scene != SceneKind::Cylinder; }

double BulkRegion::crossSection() const { return periodic() ? lx * ly : M_PI * radius * radius; }

double BulkRegion::volume() const {
  return zMax > zMin && (periodic() || radius > 0.0) ? crossSection() * (zMax - zMin) : 0.0;
}

bool BulkRegion::contains(const Vec3& p) const {
  if (p[2] < zMin || p[2] > zMax) return false;
  return periodic() || p[0] * p[0] + p[1] * p[1] <= radius * radius;
}

namespace {

/// Horizontal area of the whole cell [d^2].
double cellArea(const schema::Cell& cell) {
  if (cell.scene == SceneKind::Cylinder) {
    if (!(cell.cylinderDiameter > 0.0))
      throw std::invalid_argument(
          "Packing: cylinderDiameter = " + std::to_string(cell.cylinderDiameter) + " must be > 0");
    return M_PI * 0.25 * cell.cylinderDiameter * cell.cylinderDiameter;
  }
  if (!(cell.lx > 0.0) || !(cell.ly > 0.0))
    throw std::invalid_argument("Packing: periodic cell lx = " + std::to_string(cell.lx) +
                                ", ly = " + std::to_string(cell.ly) + " must be > 0");
  return cell.lx * cell.ly;
}

/// Maps particle ids to indices into Packing::particles.
class ParticleIndex {
 public:
  explicit ParticleIndex(const Packing& packing) {
    const std::size_t n = packing.particles.size();
    m_direct = true;
    for (std::size_t k = 0; k < n; ++k) {
      if (packing.particles[k].id != static_cast<std::int64_t>(k)) m_direct = false;
    }
    if (!m_direct) {
      for (std::size_t k = 0; k < n; ++k) m_map.emplace(packing.particles[k].id, k);
    }
    m_size = n;
  }
  /// Index of particle id; throws std::invalid_argument if there is none.
  std::size_t at(std::int64_t id) const {
    if (m_direct) {
      if (id >= 0 && static_cast<std::size_t>(id) < m_size) return static_cast<std::size_t>(id);
    } else if (auto it = m_map.find(id); it != m_map.end()) {
      return it->second;
    }
    throw std::invalid_argument("Packing: contact names particle " + std::to_string(id) +
                                ", which does not exist");
  }

 private:
  bool m_direct = true;
  std::size_t m_size = 0;
  std::unordered_map<std::int64_t, std::size_t> m_map;
};

bool inSet(const schema::Contact& c, ContactSet set, double minNormalForce) {
  switch (set) {
    case ContactSet::ParticleParticle:
      return c.kind != ContactKind::ParticleWall;
    case ContactSet::ParticleParticlePartial:
      return c.kind != ContactKind::ParticleWall && norm(c.normalForce) >= minNormalForce;
    case ContactSet::Base:
      return c.kind == ContactKind::ParticleFrozen ||
             (c.kind == ContactKind::ParticleWall && c.wall == WallKind::Base);
    case ContactSet::CylinderWall:
      return c.kind == ContactKind::ParticleWall && c.wall == WallKind::Cylinder;
  }
  return false;
}

/// Divides each value by the mean of the values in its slab (slab index per value).
std::vector<double> slabNormalised(const std::vector<double>& values,
                                   const std::vector<long>& slab) {
  std::vector<double> out(values.size(), 0.0);
  if (values.empty()) return out;
  const auto [lo, hi] = std::minmax_element(slab.begin(), slab.end());
  const auto slabs = static_cast<std::size_t>(*hi - *lo + 1);
  std::vector<double> sum(slabs, 0.0);
  std::vector<double> count(slabs, 0.0);
  for (std::size_t k = 0; k < values.size(); ++k) {
    const auto s = static_cast<std::size_t>(slab[k] - *lo);
    sum[s] += values[k];
    count[s] += 1.0;
  }
  for (std::size_t k = 0; k < values.size(); ++k) {
    const auto s = static_cast<std::size_t>(slab[k] - *lo);
    const double mean = sum[s] / count[s];
    out[k] = mean > 0.0 ? values[k] / mean : 0.0;
  }
  return out;
}

std::vector<double> globalNormalised(const std::vector<double>& values, double mean) {
  std::vector<double> out(values.size(), 0.0);
  if (mean > 0.0) {
    for (std::size_t k = 0; k < values.size(); ++k) out[k] = values[k] / mean;
  }
  return out;
}

double mean(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
}

/// Wall-clock stopwatch that appends named laps to AnalysisTimings.
class Stopwatch {
 public:
  explicit Stopwatch(AnalysisTimings* timings) : m_timings(timings), m_last(now()) {}
  void lap(const std::string& name) {
    const auto t = now();
    if (m_timings)
      m_timings->seconds.emplace_back(name, std::chrono::duration<double>(t - m_last).count());
    m_last = t;
  }

 private:
  static std::chrono::steady_clock::time_point now() { return std::chrono::steady_clock::now(); }
  AnalysisTimings* m_timings;
  std::chrono::steady_clock::time_point m_last;
};

}  // namespace

schema::PhiProfile phiProfile(const Packing& packing, double binWidth) {
  if (!(binWidth > 0.0)) throw std::invalid_argument("phiProfile: binWidth must be > 0");
  const double area = cellArea(packing.cell);
  const double bottom = packing.cell.baseZ;
  double top = bottom;
  for (const schema::Particle& p : packing.particles) top = std::max(top, p.position[2] + p.radius);
  schema::PhiProfile profile;
  profile.binWidth = binWidth;
  const auto bins = static_cast<std::size_t>(std::ceil((top - bottom) / binWidth));
  std::vector<double> volume(bins, 0.0);
  for (const schema::Particle& p : packing.particles) {
    const double zc = p.position[2];
    const long first =
        std::max(0L, static_cast<long>(std::floor((zc - p.radius - bottom) / binWidth)));
    const long last = std::min(static_cast<long>(bins) - 1,
                               static_cast<long>(std::floor((zc + p.radius - bottom) / binWidth)));
    for (long k = first; k <= last; ++k) {
      const double a = bottom + k * binWidth;
      volume[static_cast<std::size_t>(k)] += sphereSlabVolume(zc, p.radius, a, a + binWidth);
    }
  }
  for (std::size_t k = 0; k < bins; ++k) {
    profile.z.push_back(bottom + (k + 0.5) * binWidth);
    profile.phi.push_back(volume[k] / (area * binWidth));
  }
  return profile;
}

namespace {

/// The free surface from a profile: the highest z where phi >= fraction x median phi (median
/// over bins with phi > 0.05), interpolated linearly towards the next bin centre.
double freeSurface(const schema::PhiProfile& profile, double fraction, double fallback) {
  std::vector<double> filled;
  for (double phi : profile.phi) {
    if (phi > 0.05) filled.push_back(phi);
  }
  if (filled.empty()) return fallback;
  std::nth_element(filled.begin(), filled.begin() + filled.size() / 2, filled.end());
  const double threshold = fraction * filled[filled.size() / 2];
  for (std::size_t k = profile.phi.size(); k-- > 0;) {
    if (profile.phi[k] < threshold) continue;
    if (k + 1 == profile.phi.size()) return profile.z[k] + 0.5 * profile.binWidth;
    const double p0 = profile.phi[k], p1 = profile.phi[k + 1];
    return profile.z[k] + (p0 - threshold) / (p0 - p1) * profile.binWidth;
  }
  return fallback;
}

BulkRegion regionFromProfile(const Packing& packing, const AnalysisConfig& config,
                             const schema::PhiProfile& profile) {
  const schema::Cell& cell = packing.cell;
  BulkRegion region;
  region.scene = cell.scene;
  region.zBase = cell.scene == SceneKind::PeriodicRough && cell.roughBaseTop > cell.baseZ
                     ? cell.roughBaseTop
                     : cell.baseZ;
  region.zTop = freeSurface(profile, config.surfacePhiFraction, region.zBase);
  region.zMin = region.zBase + config.bulkMarginBase;
  region.zMax = region.zTop - config.bulkMarginTop;
  if (cell.scene == SceneKind::Cylinder) {
    region.radius = std::max(0.0, 0.5 * cell.cylinderDiameter - config.bulkMarginWall);
  } else {
    region.lx = cell.lx;
    region.ly = cell.ly;
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
    for (const schema::Particle& p : packing.particles) {
      x0 = std::min(x0, p.position[0]);
      y0 = std::min(y0, p.position[1]);
    }
    region.x0 = std::isfinite(x0) ? x0 : 0.0;
    region.y0 = std::isfinite(y0) ? y0 : 0.0;
  }
  return region;
}

}  // namespace

BulkRegion bulkRegion(const Packing& packing, const AnalysisConfig& config) {
  config.validate();
  return regionFromProfile(packing, config, phiProfile(packing, config.profileBinWidth));
}

NormalisedForces normalisedForces(const Packing& packing, const AnalysisConfig& config,
                                  const BulkRegion& region, ContactSet set) {
  NormalisedForces out;
  const double minNormalForce = packing.particleMass * packing.gravity;
  std::vector<double> fn, ft;
  std::vector<long> slab;
  for (std::size_t k = 0; k < packing.contacts.size(); ++k) {
    const schema::Contact& c = packing.contacts[k];
    if (!inSet(c, set, minNormalForce)) continue;
    out.contact.push_back(k);
    fn.push_back(norm(c.normalForce));
    ft.push_back(norm(c.tangentialForce));
    slab.push_back(static_cast<long>(std::floor((c.point[2] - region.zBase) / config.slabWidth)));
    out.bulk.push_back(region.contains(c.point) ? 1 : 0);
  }
  out.meanFn = mean(fn);
  out.meanFt = mean(ft);
  const bool depth = region.periodic() && (set == ContactSet::ParticleParticle ||
                                           set == ContactSet::ParticleParticlePartial);
  if (depth) {
    out.normalisation = "depth";
    out.fn = slabNormalised(fn, slab);
    out.ft = slabNormalised(ft, slab);
  } else {
    out.normalisation = "global";
    out.fn = globalNormalised(fn, out.meanFn);
    out.ft = globalNormalised(ft, out.meanFt);
  }
  return out;
}

PackingContext::PackingContext(const Packing& packing_, const AnalysisConfig& config_)
    : packing(packing_), config(config_) {
  config.validate();
  const ParticleIndex index(packing);
  endI.reserve(packing.contacts.size());
  endJ.reserve(packing.contacts.size());
  for (const schema::Contact& c : packing.contacts) {
    endI.push_back(index.at(c.i));
    endJ.push_back(c.kind == ContactKind::ParticleWall ? kNoParticle : index.at(c.j));
  }
  profile = phiProfile(packing, config.profileBinWidth);
  region = regionFromProfile(packing, config, profile);
  pp = normalisedForces(packing, config, region, ContactSet::ParticleParticle);
}

const PairStatistics& PackingContext::pairs() const {
  if (m_pairs) return *m_pairs;
  ContactPoints points;
  for (std::size_t k = 0; k < pp.contact.size(); ++k) {
    if (!pp.bulk[k]) continue;
    const Vec3& c = packing.contacts[pp.contact[k]].point;
    points.x.push_back(c[0]);
    points.y.push_back(c[1]);
    points.z.push_back(c[2]);
    points.fn.push_back(pp.fn[k]);
    points.ft.push_back(pp.ft[k]);
  }
  const bool correlation = config.compute.wants("force_correlation");
  const bool rdf = config.compute.wants("contact_rdf") || !correlation;
  m_pairs = pairStatistics(points, region, config.rMax, config.rBinWidth, correlation, rdf);
  return *m_pairs;
}

schema::Statistics analyse(const Packing& packing, const AnalysisConfig& config,
                           AnalysisTimings* timings) {
  Stopwatch watch(timings);
  const PackingContext context(packing, config);
  watch.lap("setup");
  schema::Statistics stats;
  stats.packing = packingScalars(context);
  watch.lap("packing_scalars");
  for (const StatisticEntry* entry : statisticEntries()) {
    if (!config.compute.wants(entry->name)) continue;
    entry->compute(context, stats);
    if (entry->timed) watch.lap(entry->name);
  }
  return stats;
}

}  // namespace granular::analysis
