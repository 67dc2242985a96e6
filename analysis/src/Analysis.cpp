#include "granular/analysis/Analysis.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "granular/analysis/ForceLaw.hpp"
#include "granular/analysis/Networks.hpp"
#include "granular/analysis/PairStatistics.hpp"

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

/// Volume of the part of a sphere of radius r centred at zc between the planes a < b:
/// pi (R^2 t - t^3 / 3) between the clipped relative heights.
double sphereSlabVolume(double zc, double r, double a, double b) {
  const double ta = std::clamp(a - zc, -r, r);
  const double tb = std::clamp(b - zc, -r, r);
  auto primitive = [r](double t) { return M_PI * (r * r * t - t * t * t / 3.0); };
  return primitive(tb) - primitive(ta);
}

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

double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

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

/// Contact endpoints as particle indices; j = npos for a wall contact.
struct ContactEnds {
  std::vector<std::size_t> i, j;
};

constexpr std::size_t kNoParticle = std::numeric_limits<std::size_t>::max();

ContactEnds contactEnds(const Packing& packing, const ParticleIndex& index) {
  ContactEnds ends;
  ends.i.reserve(packing.contacts.size());
  ends.j.reserve(packing.contacts.size());
  for (const schema::Contact& c : packing.contacts) {
    ends.i.push_back(index.at(c.i));
    ends.j.push_back(c.kind == ContactKind::ParticleWall ? kNoParticle : index.at(c.j));
  }
  return ends;
}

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

/// Histogram of a set's normalised forces, with the fit when asked.
schema::ForceDistribution distribution(const std::vector<double>& values, double meanForce,
                                       const std::string& normalisation,
                                       const AnalysisConfig& config, bool fit) {
  schema::ForceDistribution d = forceHistogram(values, config.forceBinWidth, config.forceMax);
  d.meanForce = meanForce;
  d.normalisation = normalisation;
  if (fit) d.fit = fitForceLaw(d, config.fitMin, config.fitMax, config.fitMinCount);
  return d;
}

/// Bulk subset of one component of a normalised set.
std::vector<double> bulkValues(const NormalisedForces& set, const std::vector<double>& values) {
  std::vector<double> out;
  out.reserve(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (set.bulk[k]) out.push_back(values[k]);
  }
  return out;
}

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

schema::Statistics analyse(const Packing& packing, const AnalysisConfig& config,
                           AnalysisTimings* timings) {
  config.validate();
  Stopwatch watch(timings);
  const StatisticsSelection& want = config.compute;
  schema::Statistics stats;

  // setup: particle index, profile, bulk region, normalised particle-particle forces
  const ParticleIndex index(packing);
  const ContactEnds ends = contactEnds(packing, index);
  schema::PhiProfile profile = phiProfile(packing, config.profileBinWidth);
  const BulkRegion region = regionFromProfile(packing, config, profile);
  const NormalisedForces pp =
      normalisedForces(packing, config, region, ContactSet::ParticleParticle);
  watch.lap("setup");

  // packing scalars
  schema::PackingScalars& scalars = stats.packing;
  const std::size_t particleCount = packing.particles.size();
  scalars.n = packing.mobileCount();
  scalars.height = region.zTop - region.zBase;
  scalars.bulkZMin = region.zMin;
  scalars.bulkZMax = region.zMax;
  scalars.contacts = packing.contacts.size();
  std::vector<std::size_t> degree(particleCount, 0);
  std::vector<std::size_t> adjacencyStart(particleCount + 1, 0);
  std::size_t atLimit = 0, loaded = 0;
  for (std::size_t k = 0; k < packing.contacts.size(); ++k) {
    const schema::Contact& c = packing.contacts[k];
    ++degree[ends.i[k]];
    if (ends.j[k] != kNoParticle) {
      ++degree[ends.j[k]];
      ++adjacencyStart[ends.i[k] + 1];
      ++adjacencyStart[ends.j[k] + 1];
    } else {
      ++scalars.wallContacts;
    }
    const double fnMag = norm(c.normalForce);
    if (fnMag > 0.0) {
      ++loaded;
      if (norm(c.tangentialForce) >= config.coulombTolerance * packing.friction * fnMag) ++atLimit;
    }
  }
  scalars.coulombFraction = packing.friction > 0.0 && loaded > 0
                                ? static_cast<double>(atLimit) / static_cast<double>(loaded)
                                : schema::kNotANumber;
  // neighbour lists (particle-particle contacts) for the rattler iteration
  for (std::size_t p = 0; p < particleCount; ++p) adjacencyStart[p + 1] += adjacencyStart[p];
  std::vector<std::size_t> neighbours(adjacencyStart.back());
  {
    std::vector<std::size_t> fill(adjacencyStart.begin(), adjacencyStart.end() - 1);
    for (std::size_t k = 0; k < packing.contacts.size(); ++k) {
      if (ends.j[k] == kNoParticle) continue;
      neighbours[fill[ends.i[k]]++] = ends.j[k];
      neighbours[fill[ends.j[k]]++] = ends.i[k];
    }
  }
  // rattlers: mobile particles with fewer than rattlerMinContacts contacts; their removal
  // lowers their neighbours' counts, which may make new rattlers (rattlerIterate)
  std::vector<std::size_t> remaining = degree;
  std::vector<char> rattler(particleCount, 0);
  std::vector<std::size_t> queue;
  const auto minContacts = static_cast<std::size_t>(config.rattlerMinContacts);
  for (std::size_t p = 0; p < particleCount; ++p) {
    if (!packing.particles[p].frozen && remaining[p] < minContacts) {
      rattler[p] = 1;
      queue.push_back(p);
    }
  }
  while (!queue.empty()) {
    const std::size_t p = queue.back();
    queue.pop_back();
    for (std::size_t e = adjacencyStart[p]; e < adjacencyStart[p + 1]; ++e) {
      const std::size_t q = neighbours[e];
      if (packing.particles[q].frozen || rattler[q]) continue;
      if (--remaining[q] < minContacts && config.rattlerIterate) {
        rattler[q] = 1;
        queue.push_back(q);
      }
    }
  }
  double bulkVolume = 0.0, contactSum = 0.0, stableSum = 0.0;
  std::size_t bulkParticles = 0, stableParticles = 0;
  for (std::size_t p = 0; p < particleCount; ++p) {
    const schema::Particle& particle = packing.particles[p];
    const bool insideRadially =
        region.periodic() ||
        particle.position[0] * particle.position[0] + particle.position[1] * particle.position[1] <=
            region.radius * region.radius;
    if (insideRadially && region.zMax > region.zMin)
      bulkVolume +=
          sphereSlabVolume(particle.position[2], particle.radius, region.zMin, region.zMax);
    if (particle.frozen || !region.contains(particle.position)) continue;
    ++bulkParticles;
    contactSum += static_cast<double>(degree[p]);
    if (!rattler[p]) {
      ++stableParticles;
      stableSum += static_cast<double>(remaining[p]);
    }
  }
  scalars.bulkParticles = bulkParticles;
  scalars.phiBulk = region.volume() > 0.0 ? bulkVolume / region.volume() : schema::kNotANumber;
  scalars.zMean = bulkParticles ? contactSum / bulkParticles : schema::kNotANumber;
  scalars.zMeanNoRattlers = stableParticles ? stableSum / stableParticles : schema::kNotANumber;
  scalars.rattlerFraction = bulkParticles
                                ? double(bulkParticles - stableParticles) / double(bulkParticles)
                                : schema::kNotANumber;
  scalars.bulkContacts = static_cast<std::size_t>(std::count(pp.bulk.begin(), pp.bulk.end(), 1));
  if (want.phiProfile) stats.phiProfile = std::move(profile);
  watch.lap("packing_scalars");

  // force distributions
  if (want.pfn) {
    stats.pfn = distribution(bulkValues(pp, pp.fn), pp.meanFn, pp.normalisation, config, true);
    watch.lap("pfn");
  }
  if (want.pfnPartial) {
    const NormalisedForces partial =
        normalisedForces(packing, config, region, ContactSet::ParticleParticlePartial);
    stats.pfnPartial = distribution(bulkValues(partial, partial.fn), partial.meanFn,
                                    partial.normalisation, config, true);
    watch.lap("pfn_partial");
  }
  if (want.pft && pp.meanFt > 0.0) {
    stats.pft = distribution(bulkValues(pp, pp.ft), pp.meanFt, pp.normalisation, config, true);
    watch.lap("pft");
  }
  if (want.pfnBase) {
    const NormalisedForces base = normalisedForces(packing, config, region, ContactSet::Base);
    if (!base.fn.empty())
      stats.pfnBase = distribution(base.fn, base.meanFn, base.normalisation, config, true);
    watch.lap("pfn_base");
  }
  if (want.pfnWall && packing.cell.scene == SceneKind::Cylinder) {
    const NormalisedForces wall =
        normalisedForces(packing, config, region, ContactSet::CylinderWall);
    if (!wall.fn.empty())
      stats.pfnWall = distribution(wall.fn, wall.meanFn, wall.normalisation, config, true);
    watch.lap("pfn_wall");
  }

  // pair statistics of the bulk contact points
  if (want.forceCorrelation || want.contactRdf) {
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
    PairStatistics pairs = pairStatistics(points, region, config.rMax, config.rBinWidth,
                                          want.forceCorrelation, want.contactRdf);
    stats.forceCorrelation = std::move(pairs.forceCorrelation);
    stats.contactRdf = std::move(pairs.contactRdf);
    watch.lap(want.forceCorrelation && want.contactRdf ? "force_correlation+contact_rdf"
              : want.forceCorrelation                  ? "force_correlation"
                                                       : "contact_rdf");
  }

  // contact geometry and networks of the bulk particle-particle contacts
  if (want.contactAngles) {
    std::vector<Vec3> directions;
    std::vector<double> fn;
    for (std::size_t k = 0; k < pp.contact.size(); ++k) {
      if (!pp.bulk[k]) continue;
      const std::size_t c = pp.contact[k];
      Vec3 n = packing.contacts[c].normal;
      if (!(norm(n) > 0.0)) {
        const Vec3& a = packing.particles[ends.i[c]].position;
        const Vec3& b = packing.particles[ends.j[c]].position;
        n = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
      }
      directions.push_back(n);
      fn.push_back(pp.fn[k]);
    }
    stats.contactAngles = contactAngles(directions, fn, config.fcut, config.angleBinWidthDeg);
    watch.lap("contact_angles");
  }
  if (want.networks) {
    std::vector<Bond> bonds;
    for (std::size_t k = 0; k < pp.contact.size(); ++k) {
      if (!pp.bulk[k]) continue;
      const std::size_t c = pp.contact[k];
      bonds.push_back(Bond{ends.i[c], ends.j[c], pp.fn[k]});
    }
    stats.networks = forceNetworks(bonds, particleCount, config.fcutGrid);
    watch.lap("networks");
  }
  return stats;
}

}  // namespace granular::analysis
