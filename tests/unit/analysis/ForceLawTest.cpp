// Acceptance 1: forces drawn from seed Eq. 1 with known (a, b, beta) are fitted back.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/ForceLaw.hpp"

namespace granular::analysis {
namespace {

using testing::ForceLawSampler;

struct KnownLaw {
  double a, b, beta;
};

/// The paper's b = 0.65 with the beta that makes the mean 1 and a the normalisation, so the
/// law is a fixed point of f = F / F̄.
KnownLaw unitMeanLaw(double b) {
  const double beta = testing::betaForUnitMean(b);
  double z = 0.0, mean = 0.0;
  testing::forceLawMoments(b, beta, z, mean);
  return KnownLaw{1.0 / z, b, beta};
}

TEST(ForceLaw, DensityIsTheSeedEquation) {
  EXPECT_DOUBLE_EQ(forceLawDensity(0.0, 2.0, 0.5, 1.5), 1.0);
  EXPECT_NEAR(forceLawDensity(1.0, 2.55, 0.65, 1.35),
              2.55 * (1.0 - 0.65 * std::exp(-1.0)) * std::exp(-1.35), 1e-15);
}

TEST(ForceLaw, HistogramIsANormalisedDensity) {
  const std::vector<double> values{0.05, 0.15, 0.15, 0.25, 9.0};
  const schema::ForceDistribution h = forceHistogram(values, 0.1, 1.0);
  ASSERT_EQ(h.f.size(), 10u);
  EXPECT_EQ(h.counts[1], 2u);
  EXPECT_EQ(h.overflow, 1u);
  EXPECT_EQ(h.samples, 5u);
  EXPECT_NEAR(h.p[1], 2.0 / (5 * 0.1), 1e-12);
  EXPECT_NEAR(h.pStderr[1], std::sqrt(2.0 * (1.0 - 2.0 / 5.0)) / (5 * 0.1), 1e-12);
  EXPECT_THROW(forceHistogram({-1.0}, 0.1, 1.0), std::invalid_argument);
}

TEST(ForceLaw, FitRecoversKnownParametersFromSamples) {
  const KnownLaw law = unitMeanLaw(0.65);
  std::mt19937_64 rng(20020601);
  ForceLawSampler sample(law.b, law.beta);
  std::vector<double> values(100000);
  for (double& v : values) v = sample(rng);
  const schema::ForceDistribution h = forceHistogram(values, 0.1, 8.0);
  const auto fit = fitForceLaw(h, 0.0, 8.0, 10);
  ASSERT_TRUE(fit.has_value());
  ASSERT_TRUE(fit->converged);
  std::printf(
      "[fit from samples] true a=%.4f b=%.4f beta=%.4f; fit a=%.4f+-%.4f b=%.4f+-%.4f "
      "beta=%.4f+-%.4f chi2r=%.3f range [%.2f, %.2f]\n",
      law.a, law.b, law.beta, fit->a, fit->aStderr, fit->b, fit->bStderr, fit->beta,
      fit->betaStderr, fit->reducedChiSquare, fit->fMin, fit->fMax);
  EXPECT_LT(std::abs(fit->beta - law.beta) / law.beta, 0.03);
  EXPECT_LT(std::abs(fit->a - law.a), 2.0 * fit->aStderr);
  EXPECT_LT(std::abs(fit->b - law.b), 2.0 * fit->bStderr);
  EXPECT_LT(std::abs(fit->beta - law.beta), 2.0 * fit->betaStderr);
  // binomial weights: a correct model gives a reduced chi-square near 1
  EXPECT_GT(fit->reducedChiSquare, 0.6);
  EXPECT_LT(fit->reducedChiSquare, 1.5);
  EXPECT_GT(fit->bins, 40u);
  EXPECT_DOUBLE_EQ(fit->fMin, 0.0);
}

TEST(ForceLaw, FitRejectsAWrongLaw) {
  // a narrow Gaussian peak at f = 2 is not seed Eq. 1: the fit must say so (chi-square)
  std::mt19937_64 rng(7);
  std::normal_distribution<double> peak(2.0, 0.4);
  std::vector<double> values;
  while (values.size() < 100000) {
    if (const double v = peak(rng); v >= 0.0) values.push_back(v);
  }
  const auto fit = fitForceLaw(forceHistogram(values, 0.1, 8.0), 0.0, 8.0, 10);
  ASSERT_TRUE(fit.has_value());
  EXPECT_GT(fit->reducedChiSquare, 10.0);
}

TEST(ForceLaw, TooFewBinsGiveNoFit) {
  const auto fit = fitForceLaw(forceHistogram({0.1, 0.2, 0.3}, 0.1, 8.0), 0.0, 8.0, 1);
  EXPECT_FALSE(fit.has_value());
}

TEST(ForceLaw, AnalyseRecoversTheLawOfACylinderPacking) {
  // 1e5 bulk contacts in a cylinder (global normalisation) with F = 3.7 f, f from the law
  const KnownLaw law = unitMeanLaw(0.65);
  schema::Packing p = testing::cubicLattice(40, 40, 30, true, 40.0);
  std::mt19937_64 rng(1303);
  ForceLawSampler sample(law.b, law.beta);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < 100000; ++k) {
    const double rho = 16.0 * std::sqrt(unit(rng)), phi = 2.0 * M_PI * unit(rng);
    const schema::Vec3 point{rho * std::cos(phi), rho * std::sin(phi), 6.0 + 18.0 * unit(rng)};
    testing::addSyntheticContact(p, point, {0.0, 0.0, 1.0}, 3.7 * sample(rng), 0.0);
  }
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"pfn"});
  const schema::Statistics stats = analyse(p, config);
  ASSERT_TRUE(stats.pfn && stats.pfn->fit);
  EXPECT_EQ(stats.pfn->samples, 100000u);
  EXPECT_EQ(stats.pfn->normalisation, "global");
  const schema::ForceLawFit& fit = *stats.pfn->fit;
  std::printf(
      "[fit via analyse] true a=%.4f b=%.4f beta=%.4f; fit a=%.4f+-%.4f b=%.4f+-%.4f "
      "beta=%.4f+-%.4f (beta error %.2f %%) chi2r=%.3f\n",
      law.a, law.b, law.beta, fit.a, fit.aStderr, fit.b, fit.bStderr, fit.beta, fit.betaStderr,
      100.0 * (fit.beta - law.beta) / law.beta, fit.reducedChiSquare);
  EXPECT_LT(std::abs(fit.beta - law.beta) / law.beta, 0.03);
  EXPECT_LT(std::abs(fit.a - law.a), 2.0 * fit.aStderr);
  EXPECT_LT(std::abs(fit.b - law.b), 2.0 * fit.bStderr);
  EXPECT_NEAR(stats.pfn->meanForce, 3.7, 0.05);
}

}  // namespace
}  // namespace granular::analysis
