// Acceptance 4: isotropic bond directions give P(theta) ∝ sin(theta) within 5 % per 10° bin;
// a simple cubic lattice gives only 0° and 90°.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Networks.hpp"

namespace granular::analysis {
namespace {

TEST(ContactAngles, AngleWithTheVertical) {
  EXPECT_DOUBLE_EQ(verticalAngleDeg({0, 0, 1}), 0.0);
  EXPECT_DOUBLE_EQ(verticalAngleDeg({0, 0, -2}), 0.0);
  EXPECT_DOUBLE_EQ(verticalAngleDeg({1, 0, 0}), 90.0);
  EXPECT_NEAR(verticalAngleDeg({1, 0, 1}), 45.0, 1e-12);
  EXPECT_TRUE(std::isnan(verticalAngleDeg({0, 0, 0})));
}

TEST(ContactAngles, IsotropicDirectionsFollowSinTheta) {
  std::mt19937_64 rng(31415);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::exponential_distribution<double> force(1.0);
  std::vector<schema::Vec3> directions(400000);
  std::vector<double> fn(directions.size());
  for (std::size_t k = 0; k < directions.size(); ++k) {
    directions[k] = {gauss(rng), gauss(rng), gauss(rng)};
    fn[k] = force(rng);
  }
  const schema::ContactAngles a = contactAngles(directions, fn, 2.0, 10.0);
  ASSERT_EQ(a.all.size(), 9u);
  double worst = 0.0, worstStrong = 0.0;
  for (std::size_t k = 0; k < 9; ++k) {
    const double lo = 10.0 * k * M_PI / 180.0, hi = 10.0 * (k + 1) * M_PI / 180.0;
    const double expected = std::cos(lo) - std::cos(hi);  // ∫ sin(theta) over the bin
    worst = std::max(worst, std::abs(a.all[k] * 10.0 / expected - 1.0));
    worstStrong = std::max(worstStrong, std::abs(a.strong[k] * 10.0 / expected - 1.0));
  }
  std::printf(
      "[angles] isotropic: max relative deviation from sin(theta) per 10 deg bin: "
      "all %.4f, strong (%zu) %.4f\n",
      worst, a.strongCount, worstStrong);
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(worstStrong, 0.10);
  EXPECT_NEAR(double(a.strongCount) / a.allCount, std::exp(-2.0), 0.005);
}

TEST(ContactAngles, CubicLatticeHasOnlyVerticalAndHorizontalBonds) {
  schema::Packing p = testing::cubicLattice(12, 12, 24);
  const int n = 12;
  auto index = [n](int i, int j, int k) { return std::size_t((k * n + j) * n + i); };
  for (int k = 0; k < 24; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        testing::addPairContact(p, index((i + 1) % n, j, k), index(i, j, k), 1.0, 0.0);
        testing::addPairContact(p, index(i, (j + 1) % n, k), index(i, j, k), 1.0, 0.0);
        if (k + 1 < 24) testing::addPairContact(p, index(i, j, k + 1), index(i, j, k), 1.0, 0.0);
      }
    }
  }
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"contact_angles"});
  const schema::Statistics stats = analyse(p, config);
  ASSERT_TRUE(stats.contactAngles);
  const schema::ContactAngles& a = *stats.contactAngles;
  ASSERT_GT(a.allCount, 1000u);
  const std::size_t last = a.all.size() - 1;
  for (std::size_t k = 1; k < last; ++k) EXPECT_EQ(a.all[k], 0.0) << "bin " << k;
  // one vertical bond for two horizontal ones
  EXPECT_NEAR(a.all.front() * a.binWidthDeg, 1.0 / 3.0, 0.02);
  EXPECT_NEAR(a.all[last] * a.binWidthDeg, 2.0 / 3.0, 0.02);
  EXPECT_FALSE(stats.pfn.has_value());
}

}  // namespace
}  // namespace granular::analysis
