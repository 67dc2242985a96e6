#include "granular/analysis/statistics/PackingScalars.hpp"

#include <algorithm>
#include <vector>

#include "../Geometry.hpp"

namespace granular::analysis {
namespace {

/// Contacts per particle and the particle-particle neighbour lists (compressed rows).
struct ContactGraph {
  std::vector<std::size_t> degree;
  std::vector<std::size_t> start;  ///< row p is neighbours[start[p], start[p + 1])
  std::vector<std::size_t> neighbours;
};

ContactGraph contactGraph(const PackingContext& context) {
  const std::size_t n = context.packing.particles.size();
  ContactGraph g{std::vector<std::size_t>(n, 0), std::vector<std::size_t>(n + 1, 0), {}};
  for (std::size_t k = 0; k < context.endI.size(); ++k) {
    ++g.degree[context.endI[k]];
    if (context.endJ[k] == PackingContext::kNoParticle) continue;
    ++g.degree[context.endJ[k]];
    ++g.start[context.endI[k] + 1];
    ++g.start[context.endJ[k] + 1];
  }
  for (std::size_t p = 0; p < n; ++p) g.start[p + 1] += g.start[p];
  g.neighbours.resize(g.start.back());
  std::vector<std::size_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t k = 0; k < context.endI.size(); ++k) {
    const std::size_t i = context.endI[k], j = context.endJ[k];
    if (j == PackingContext::kNoParticle) continue;
    g.neighbours[fill[i]++] = j;
    g.neighbours[fill[j]++] = i;
  }
  return g;
}

/// Rattlers: mobile particles with fewer than rattlerMinContacts contacts; their removal lowers
/// their neighbours' counts (remaining), which may make new rattlers (rattlerIterate).
std::vector<char> rattlers(const PackingContext& context, const ContactGraph& g,
                           std::vector<std::size_t>& remaining) {
  const std::vector<schema::Particle>& particles = context.packing.particles;
  remaining = g.degree;
  std::vector<char> rattler(particles.size(), 0);
  std::vector<std::size_t> queue;
  const auto minContacts = static_cast<std::size_t>(context.config.rattlerMinContacts);
  for (std::size_t p = 0; p < particles.size(); ++p) {
    if (!particles[p].frozen && remaining[p] < minContacts) {
      rattler[p] = 1;
      queue.push_back(p);
    }
  }
  while (!queue.empty()) {
    const std::size_t p = queue.back();
    queue.pop_back();
    for (std::size_t e = g.start[p]; e < g.start[p + 1]; ++e) {
      const std::size_t q = g.neighbours[e];
      if (particles[q].frozen || rattler[q]) continue;
      if (--remaining[q] < minContacts && context.config.rattlerIterate) {
        rattler[q] = 1;
        queue.push_back(q);
      }
    }
  }
  return rattler;
}

/// Contact counts, the Coulomb fraction and the overlaps of the pp/pf contacts.
void contactScalars(const PackingContext& context, schema::PackingScalars& scalars) {
  const schema::Packing& packing = context.packing;
  std::size_t atLimit = 0, loaded = 0, touching = 0;
  double overlapSum = 0.0;
  for (const schema::Contact& c : packing.contacts) {
    if (c.kind == schema::ContactKind::ParticleWall) {
      ++scalars.wallContacts;
    } else {
      overlapSum += c.overlap;
      scalars.maxOverlap = std::max(scalars.maxOverlap, c.overlap);
      ++touching;
    }
    const double fnMag = norm(c.normalForce);
    if (fnMag > 0.0) {
      ++loaded;
      if (norm(c.tangentialForce) >= context.config.coulombTolerance * packing.friction * fnMag)
        ++atLimit;
    }
  }
  scalars.meanOverlap = touching > 0 ? overlapSum / static_cast<double>(touching) : 0.0;
  scalars.coulombFraction = packing.friction > 0.0 && loaded > 0
                                ? static_cast<double>(atLimit) / static_cast<double>(loaded)
                                : schema::kNotANumber;
}

}  // namespace

schema::PackingScalars packingScalars(const PackingContext& context) {
  const schema::Packing& packing = context.packing;
  const BulkRegion& region = context.region;
  schema::PackingScalars scalars;
  scalars.n = packing.mobileCount();
  scalars.height = region.zTop - region.zBase;
  scalars.bulkZMin = region.zMin;
  scalars.bulkZMax = region.zMax;
  scalars.contacts = packing.contacts.size();
  contactScalars(context, scalars);
  const ContactGraph graph = contactGraph(context);
  std::vector<std::size_t> remaining;
  const std::vector<char> rattler = rattlers(context, graph, remaining);
  double bulkVolume = 0.0, contactSum = 0.0, stableSum = 0.0;
  std::size_t bulkParticles = 0, stableParticles = 0;
  for (std::size_t p = 0; p < packing.particles.size(); ++p) {
    const schema::Particle& particle = packing.particles[p];
    const schema::Vec3& x = particle.position;
    const bool insideRadially =
        region.periodic() || x[0] * x[0] + x[1] * x[1] <= region.radius * region.radius;
    if (insideRadially && region.zMax > region.zMin)
      bulkVolume += sphereSlabVolume(x[2], particle.radius, region.zMin, region.zMax);
    if (particle.frozen || !region.contains(x)) continue;
    ++bulkParticles;
    contactSum += static_cast<double>(graph.degree[p]);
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
  const std::vector<char>& bulk = context.pp.bulk;
  scalars.bulkContacts = static_cast<std::size_t>(std::count(bulk.begin(), bulk.end(), 1));
  return scalars;
}

PackingScalarsStatistic::PackingScalarsStatistic(const AnalysisConfig& config) : Statistic(config) {
  if (config.rattlerMinContacts < 0)
    rejectConfig("rattlerMinContacts", config.rattlerMinContacts, ">= 0");
  if (!(config.coulombTolerance > 0.0 && config.coulombTolerance <= 1.0))
    rejectConfig("coulombTolerance", config.coulombTolerance, "in (0, 1]");
}

std::optional<schema::PackingScalars> PackingScalarsStatistic::compute(
    const PackingContext& context) const {
  return packingScalars(context);
}

SampleField PackingScalarsStatistic::sample(const Result& p) {
  SampleField o = SampleField::object();
  o.add("n", SampleField::count(p.n));
  o.add("phi_bulk", SampleField::number(p.phiBulk));
  o.add("z_mean", SampleField::number(p.zMean));
  o.add("z_mean_no_rattlers", SampleField::number(p.zMeanNoRattlers));
  o.add("height", SampleField::number(p.height));
  o.add("contacts", SampleField::count(p.contacts));
  o.add("wall_contacts", SampleField::count(p.wallContacts));
  o.add("coulomb_fraction", SampleField::number(p.coulombFraction));
  o.add("rattler_fraction", SampleField::number(p.rattlerFraction));
  o.add("bulk_z", SampleField::numbers({p.bulkZMin, p.bulkZMax}));
  o.add("bulk_particles", SampleField::count(p.bulkParticles));
  o.add("bulk_contacts", SampleField::count(p.bulkContacts));
  if (!p.run) return o;
  // the worker's run facts, then the overlaps (the order of the job results)
  o.add("settled", SampleField::flag(p.run->settled));
  o.add("settle_criterion", SampleField::textOf(p.run->settleCriterion));
  o.add("time", SampleField::number(p.run->time));
  o.add("frozen", SampleField::count(p.run->frozen));
  o.add("mean_overlap", SampleField::number(p.meanOverlap));
  o.add("max_overlap", SampleField::number(p.maxOverlap));
  return o;
}

}  // namespace granular::analysis
