// Acceptance 2: a depth-linear pressure, F = depth x random factor, depth-normalises back to the
// factor's distribution (Kolmogorov–Smirnov distance < 0.02).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"

namespace granular::analysis {
namespace {

/// Kolmogorov–Smirnov distance sup |F_n(x) - F(x)| of a sample against a CDF.
double ksDistance(std::vector<double> sample, const std::function<double(double)>& cdf) {
  std::sort(sample.begin(), sample.end());
  const double n = static_cast<double>(sample.size());
  double d = 0.0;
  for (std::size_t k = 0; k < sample.size(); ++k) {
    const double c = cdf(sample[k]);
    d = std::max({d, std::abs((k + 1) / n - c), std::abs(k / n - c)});
  }
  return d;
}

struct DepthLinearPile {
  schema::Packing packing;
  double top = 0.0;
};

/// 20 x 20 periodic pile 40 d tall; 120 000 contacts spread over the whole depth with
/// F_n = depth X, X ~ Exp(1), and F_t = depth Y, Y ~ U(0, 2).
DepthLinearPile depthLinearPile() {
  DepthLinearPile pile;
  pile.packing = testing::cubicLattice(20, 20, 40);
  pile.top = 40.0;
  std::mt19937_64 rng(424242);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::exponential_distribution<double> factor(1.0);
  for (int k = 0; k < 120000; ++k) {
    const schema::Vec3 point{20.0 * unit(rng), 20.0 * unit(rng), 0.5 + 39.0 * unit(rng)};
    const double depth = pile.top - point[2];
    testing::addSyntheticContact(pile.packing, point, {0.0, 0.0, 1.0}, depth * factor(rng),
                                 depth * 2.0 * unit(rng));
  }
  return pile;
}

TEST(DepthNormalisation, RecoversTheRandomFactor) {
  const DepthLinearPile pile = depthLinearPile();
  const AnalysisConfig config;
  const BulkRegion region = bulkRegion(pile.packing, config);
  EXPECT_NEAR(region.zTop, pile.top, 0.5);
  const NormalisedForces set =
      normalisedForces(pile.packing, config, region, ContactSet::ParticleParticle);
  EXPECT_EQ(set.normalisation, "depth");
  std::vector<double> fn, ft, globalFn;
  for (std::size_t k = 0; k < set.fn.size(); ++k) {
    if (!set.bulk[k]) continue;
    fn.push_back(set.fn[k]);
    ft.push_back(set.ft[k]);
    globalFn.push_back(std::hypot(pile.packing.contacts[set.contact[k]].normalForce[2], 0.0) /
                       set.meanFn);
  }
  ASSERT_GT(fn.size(), 50000u);
  const double ksNormal = ksDistance(fn, [](double x) { return 1.0 - std::exp(-x); });
  const double ksTangential =
      ksDistance(ft, [](double x) { return std::clamp(x / 2.0, 0.0, 1.0); });
  const double ksGlobal = ksDistance(globalFn, [](double x) { return 1.0 - std::exp(-x); });
  std::printf(
      "[depth normalisation] %zu bulk contacts: KS normal %.4f, tangential %.4f; "
      "without depth normalisation %.4f\n",
      fn.size(), ksNormal, ksTangential, ksGlobal);
  EXPECT_LT(ksNormal, 0.02);
  EXPECT_LT(ksTangential, 0.02);
  // the same forces normalised by one global mean are not the factor's distribution
  EXPECT_GT(ksGlobal, 0.04);
}

TEST(DepthNormalisation, SlabMeansAreOne) {
  const DepthLinearPile pile = depthLinearPile();
  AnalysisConfig config;
  config.slabWidth = 2.0;
  const BulkRegion region = bulkRegion(pile.packing, config);
  const NormalisedForces set =
      normalisedForces(pile.packing, config, region, ContactSet::ParticleParticle);
  // every slab of the set averages to exactly 1
  std::vector<double> sum(40, 0.0), count(40, 0.0);
  for (std::size_t k = 0; k < set.fn.size(); ++k) {
    const auto s = static_cast<std::size_t>(pile.packing.contacts[set.contact[k]].point[2] / 2.0);
    sum[s] += set.fn[k];
    count[s] += 1.0;
  }
  for (std::size_t s = 0; s < sum.size(); ++s) {
    if (count[s] > 0) {
      EXPECT_NEAR(sum[s] / count[s], 1.0, 1e-12) << "slab " << s;
    }
  }
}

TEST(DepthNormalisation, PartialSetDropsForcesBelowOneWeight) {
  schema::Packing p = testing::cubicLattice(10, 10, 20);
  // forces 0.5 (dropped), 2 and 4 in one slab: the partial set keeps 2 and 4, mean 3
  for (double f : {0.5, 2.0, 4.0})
    testing::addSyntheticContact(p, {5.0, 5.0, 10.2}, {0, 0, 1}, f, 0);
  const AnalysisConfig config;
  const BulkRegion region = bulkRegion(p, config);
  const NormalisedForces partial =
      normalisedForces(p, config, region, ContactSet::ParticleParticlePartial);
  ASSERT_EQ(partial.fn.size(), 2u);
  EXPECT_NEAR(partial.fn[0], 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(partial.fn[1], 4.0 / 3.0, 1e-12);
  const NormalisedForces full = normalisedForces(p, config, region, ContactSet::ParticleParticle);
  ASSERT_EQ(full.fn.size(), 3u);
  EXPECT_NEAR(full.fn[0], 0.5 / (6.5 / 3.0), 1e-12);
}

TEST(DepthNormalisation, CylinderUsesTheGlobalMean) {
  schema::Packing p = testing::cubicLattice(20, 20, 20, true, 20.0);
  testing::addSyntheticContact(p, {0.0, 0.0, 3.0}, {0, 0, 1}, 1.0, 0.0);
  testing::addSyntheticContact(p, {0.0, 0.0, 15.0}, {0, 0, 1}, 3.0, 0.0);
  const AnalysisConfig config;
  const NormalisedForces set =
      normalisedForces(p, config, bulkRegion(p, config), ContactSet::ParticleParticle);
  EXPECT_EQ(set.normalisation, "global");
  EXPECT_NEAR(set.fn[0], 0.5, 1e-12);
  EXPECT_NEAR(set.fn[1], 1.5, 1e-12);
}

}  // namespace
}  // namespace granular::analysis
