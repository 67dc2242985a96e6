// Acceptance 3: Poisson-random contact points have g(r) = 1 and, with independent random
// forces, F(r) = mean(f)^2, within 3 % for r in [1, 5] d; both periodic and cylinder regions.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "granular/analysis/PairStatistics.hpp"

namespace granular::analysis {
namespace {

BulkRegion periodicSlab() {
  BulkRegion region;
  region.scene = schema::SceneKind::PeriodicFlat;
  region.lx = 20.0;
  region.ly = 20.0;
  region.zMin = 5.0;
  region.zMax = 25.0;
  return region;
}

BulkRegion cylinderCore() {
  BulkRegion region;
  region.scene = schema::SceneKind::Cylinder;
  region.radius = 12.0;
  region.zMin = 5.0;
  region.zMax = 25.0;
  return region;
}

/// Uniform points inside the region with independent forces f_n ~ Exp(1), f_t ~ U(0, 2).
ContactPoints poissonPoints(const BulkRegion& region, double density, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::exponential_distribution<double> exponential(1.0);
  const auto count = static_cast<std::size_t>(density * region.volume());
  ContactPoints p;
  while (p.x.size() < count) {
    double x = 0.0, y = 0.0;
    if (region.periodic()) {
      x = region.x0 + region.lx * unit(rng);
      y = region.y0 + region.ly * unit(rng);
    } else {
      x = region.radius * (2.0 * unit(rng) - 1.0);
      y = region.radius * (2.0 * unit(rng) - 1.0);
      if (x * x + y * y > region.radius * region.radius) continue;
    }
    p.x.push_back(x);
    p.y.push_back(y);
    p.z.push_back(region.zMin + (region.zMax - region.zMin) * unit(rng));
    p.fn.push_back(exponential(rng));
    p.ft.push_back(2.0 * unit(rng));
  }
  return p;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

void expectIdealGas(const BulkRegion& region, const char* name) {
  const ContactPoints points = poissonPoints(region, 4.0, 99);
  const PairStatistics pairs = pairStatistics(points, region, 5.0, 0.05, true, true);
  ASSERT_TRUE(pairs.contactRdf && pairs.forceCorrelation);
  const double fn2 = mean(points.fn) * mean(points.fn);
  const double ft2 = mean(points.ft) * mean(points.ft);
  double worstG = 0.0, worstFn = 0.0, worstFt = 0.0;
  for (std::size_t k = 0; k < pairs.contactRdf->r.size(); ++k) {
    const double r = pairs.contactRdf->r[k];
    if (r < 1.0 || r > 5.0) continue;
    worstG = std::max(worstG, std::abs(pairs.contactRdf->g[k] - 1.0));
    worstFn = std::max(worstFn, std::abs(pairs.forceCorrelation->normal[k] / fn2 - 1.0));
    worstFt = std::max(worstFt, std::abs(pairs.forceCorrelation->tangential[k] / ft2 - 1.0));
  }
  std::printf(
      "[%s] %zu points: max |g - 1| = %.4f, max |F_n/mean^2 - 1| = %.4f, "
      "max |F_t/mean^2 - 1| = %.4f over r in [1, 5]\n",
      name, points.x.size(), worstG, worstFn, worstFt);
  EXPECT_LT(worstG, 0.03);
  EXPECT_LT(worstFn, 0.03);
  EXPECT_LT(worstFt, 0.03);
}

TEST(PairStatistics, PoissonPointsInAPeriodicSlab) { expectIdealGas(periodicSlab(), "periodic"); }

TEST(PairStatistics, PoissonPointsInACylinder) { expectIdealGas(cylinderCore(), "cylinder"); }

TEST(PairStatistics, PairCountsMatchBruteForce) {
  // small set: the cell list must find exactly the pairs an O(M^2) loop finds
  const BulkRegion region = periodicSlab();
  const ContactPoints points = poissonPoints(region, 0.1, 5);
  const PairStatistics pairs = pairStatistics(points, region, 5.0, 0.5, true, false);
  std::vector<std::size_t> brute(10, 0);
  for (std::size_t i = 0; i < points.x.size(); ++i) {
    for (std::size_t j = i + 1; j < points.x.size(); ++j) {
      double dx = points.x[i] - points.x[j], dy = points.y[i] - points.y[j];
      dx -= 20.0 * std::nearbyint(dx / 20.0);
      dy -= 20.0 * std::nearbyint(dy / 20.0);
      const double r = std::sqrt(dx * dx + dy * dy + std::pow(points.z[i] - points.z[j], 2));
      if (r < 5.0) ++brute[static_cast<std::size_t>(r / 0.5)];
    }
  }
  ASSERT_TRUE(pairs.forceCorrelation);
  EXPECT_EQ(pairs.forceCorrelation->pairs, brute);
}

TEST(PairStatistics, PairCountsMatchBruteForceInSmallAndOpenRegions) {
  // a box of 8 with rMax 4: four cells per axis, the stencil wraps onto itself (deduplicated);
  // and a cylinder, with no periodicity at all
  BulkRegion small = periodicSlab();
  small.lx = small.ly = 8.0;
  BulkRegion open = cylinderCore();
  for (const BulkRegion& region : {small, open}) {
    const ContactPoints points = poissonPoints(region, 0.3, 6);
    const PairStatistics pairs = pairStatistics(points, region, 4.0, 0.5, true, false);
    std::vector<std::size_t> brute(8, 0);
    for (std::size_t i = 0; i < points.x.size(); ++i) {
      for (std::size_t j = i + 1; j < points.x.size(); ++j) {
        double dx = points.x[i] - points.x[j], dy = points.y[i] - points.y[j];
        if (region.periodic()) {
          dx -= region.lx * std::nearbyint(dx / region.lx);
          dy -= region.ly * std::nearbyint(dy / region.ly);
        }
        const double r = std::sqrt(dx * dx + dy * dy + std::pow(points.z[i] - points.z[j], 2));
        if (r < 4.0) ++brute[static_cast<std::size_t>(r / 0.5)];
      }
    }
    ASSERT_TRUE(pairs.forceCorrelation);
    EXPECT_EQ(pairs.forceCorrelation->pairs, brute) << (region.periodic() ? "periodic" : "open");
  }
}

TEST(PairStatistics, CorrelatedForcesShowUp) {
  // forces that grow with x are correlated at short range: F(r) at small r exceeds mean^2
  const BulkRegion region = periodicSlab();
  ContactPoints points = poissonPoints(region, 2.0, 11);
  for (std::size_t k = 0; k < points.x.size(); ++k)
    points.fn[k] = 1.0 + std::sin(2.0 * M_PI * points.x[k] / 20.0);
  const PairStatistics pairs = pairStatistics(points, region, 5.0, 0.25, true, false);
  const double m = mean(points.fn);
  EXPECT_GT(pairs.forceCorrelation->normal[4] / (m * m), 1.3);
}

TEST(PairStatistics, RejectsACutoffBeyondHalfTheBox) {
  EXPECT_THROW(
      pairStatistics(poissonPoints(periodicSlab(), 0.1, 1), periodicSlab(), 10.5, 0.1, true, true),
      std::invalid_argument);
}

}  // namespace
}  // namespace granular::analysis
