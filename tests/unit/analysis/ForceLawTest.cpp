// Forces drawn from seed Eq. 1 with known (a, b, beta) are fitted back: once at 1e5 samples,
// and over ensembles of draws at n = 2 000 and 40 000 (bias, scatter against the reported
// standard errors); the Poisson fit of a distribution that falls faster than Eq. 1 does not
// move with the number of samples.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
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

ForceLawFitOptions chiSquare() {
  ForceLawFitOptions o;
  o.method = FitMethod::ChiSquare;
  return o;
}

TEST(ForceLaw, MethodNames) {
  EXPECT_STREQ(fitMethodName(FitMethod::Poisson), "poisson");
  EXPECT_STREQ(fitMethodName(FitMethod::ChiSquare), "chi2");
  EXPECT_EQ(fitMethodFromName("poisson"), FitMethod::Poisson);
  EXPECT_EQ(fitMethodFromName("chi2"), FitMethod::ChiSquare);
  EXPECT_FALSE(fitMethodFromName("least_squares").has_value());
  EXPECT_EQ(AnalysisConfig{}.fitMethod, FitMethod::Poisson);
  AnalysisConfig bad;
  bad.fitMinSamples = 0;
  try {
    bad.validate();
    ADD_FAILURE() << "accepted fitMinSamples = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fitMinSamples = 0"), std::string::npos) << e.what();
  }
}

TEST(ForceLaw, ChiSquareFitRecoversKnownParametersFromSamples) {
  const KnownLaw law = unitMeanLaw(0.65);
  std::mt19937_64 rng(20020601);
  ForceLawSampler sample(law.b, law.beta);
  std::vector<double> values(100000);
  for (double& v : values) v = sample(rng);
  const schema::ForceDistribution h = forceHistogram(values, 0.1, 8.0);
  const auto fit = fitForceLaw(h, chiSquare()).fit;
  ASSERT_TRUE(fit.has_value());
  EXPECT_EQ(fit->method, "chi2");
  EXPECT_TRUE(std::isnan(fit->deviancePerDof));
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

TEST(ForceLaw, PoissonFitRecoversKnownParametersFromSamples) {
  const KnownLaw law = unitMeanLaw(0.65);
  std::mt19937_64 rng(20020601);
  ForceLawSampler sample(law.b, law.beta);
  std::vector<double> values(100000);
  for (double& v : values) v = sample(rng);
  const auto fit = fitForceLaw(forceHistogram(values, 0.1, 8.0), ForceLawFitOptions{}).fit;
  ASSERT_TRUE(fit.has_value());
  ASSERT_TRUE(fit->converged);
  EXPECT_EQ(fit->method, "poisson");
  EXPECT_TRUE(std::isnan(fit->reducedChiSquare));
  EXPECT_LT(std::abs(fit->a - law.a), 2.0 * fit->aStderr);
  EXPECT_LT(std::abs(fit->b - law.b), 2.0 * fit->bStderr);
  EXPECT_LT(std::abs(fit->beta - law.beta), 2.0 * fit->betaStderr);
  // the correct model: deviance per degree of freedom near 1, every bin of [0, 8] used
  EXPECT_GT(fit->deviancePerDof, 0.5);
  EXPECT_LT(fit->deviancePerDof, 1.5);
  EXPECT_EQ(fit->bins, 80u);
  EXPECT_EQ(fit->degreesOfFreedom, 77u);
  EXPECT_DOUBLE_EQ(fit->fMin, 0.0);
  EXPECT_NEAR(fit->fMax, 8.0, 1e-12);
}

/// Mean, sample standard deviation and mean reported standard error of one fitted parameter
/// over an ensemble of draws.
struct Ensemble {
  std::vector<double> values, errors;
  double mean() const { return std::accumulate(values.begin(), values.end(), 0.0) / values.size(); }
  double sd() const {
    const double m = mean();
    double s = 0.0;
    for (double v : values) s += (v - m) * (v - m);
    return std::sqrt(s / (values.size() - 1));
  }
  double meanError() const {
    return std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size();
  }
};

/// Fits `draws` independent samples of n values of the law; checks that the bias of a, b and
/// beta is below a third of their scatter and that the reported standard errors match the
/// scatter within a factor 1.5.
void checkEnsemble(std::size_t n, int draws, std::uint64_t seed) {
  const KnownLaw law = unitMeanLaw(0.65);
  std::mt19937_64 rng(seed);
  ForceLawSampler sample(law.b, law.beta);
  Ensemble a, b, beta;
  std::vector<double> values(n);
  for (int d = 0; d < draws; ++d) {
    for (double& v : values) v = sample(rng);
    const auto fit = fitForceLaw(forceHistogram(values, 0.1, 8.0), ForceLawFitOptions{}).fit;
    ASSERT_TRUE(fit && fit->converged) << "draw " << d;
    a.values.push_back(fit->a);
    a.errors.push_back(fit->aStderr);
    b.values.push_back(fit->b);
    b.errors.push_back(fit->bStderr);
    beta.values.push_back(fit->beta);
    beta.errors.push_back(fit->betaStderr);
  }
  const struct {
    const char* name;
    double truth;
    const Ensemble& e;
  } parameters[] = {{"a", law.a, a}, {"b", law.b, b}, {"beta", law.beta, beta}};
  for (const auto& p : parameters) {
    const double bias = p.e.mean() - p.truth, sd = p.e.sd(), ratio = p.e.meanError() / sd;
    std::printf(
        "[ensemble n=%zu, %d draws] %-4s true %.4f bias %+.5f sd %.5f bias/sd %+.3f "
        "stderr/sd %.3f\n",
        n, draws, p.name, p.truth, bias, sd, bias / sd, ratio);
    EXPECT_LT(std::abs(bias), sd / 3.0) << p.name << " at n = " << n;
    EXPECT_GT(ratio, 1.0 / 1.5) << p.name << " at n = " << n;
    EXPECT_LT(ratio, 1.5) << p.name << " at n = " << n;
  }
}

TEST(ForceLaw, PoissonFitIsUnbiasedWithHonestErrorsAt2000Samples) { checkEnsemble(2000, 60, 1998); }

TEST(ForceLaw, PoissonFitIsUnbiasedWithHonestErrorsAt40000Samples) {
  checkEnsemble(40000, 50, 2002);
}

/// A distribution like the measured ones: seed Eq. 1 up to f = 2.5, falling faster beyond
/// (an extra Gaussian factor exp(-(f - 2.5)^2 / (2 0.7^2))), rescaled to mean 1.
std::vector<double> fasterThanExponentialTail(std::size_t n, std::mt19937_64& rng) {
  const KnownLaw law = unitMeanLaw(0.65);
  ForceLawSampler sample(law.b, law.beta);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> values;
  while (values.size() < n) {
    const double f = sample(rng);
    const double excess = std::max(0.0, f - 2.5);
    if (unit(rng) < std::exp(-excess * excess / (2.0 * 0.7 * 0.7))) values.push_back(f);
  }
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  for (double& v : values) v /= mean;
  return values;
}

/// Mean beta over `repeats` random subsets of `size` values of the pool, the mean of its
/// reported standard error, and the fit of the whole pool.
struct SubsampleBeta {
  double beta = 0.0, stderrBeta = 0.0;
};
SubsampleBeta subsampleBeta(const std::vector<double>& pool, std::size_t size, int repeats,
                            const ForceLawFitOptions& options, std::mt19937_64& rng) {
  std::vector<double> shuffled = pool;
  SubsampleBeta out;
  for (int r = 0; r < repeats; ++r) {
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    const std::vector<double> subset(shuffled.begin(), shuffled.begin() + size);
    const auto fit = fitForceLaw(forceHistogram(subset, 0.1, 8.0), options).fit;
    EXPECT_TRUE(fit && fit->converged);
    if (!fit) continue;
    out.beta += fit->beta / repeats;
    out.stderrBeta += fit->betaStderr / repeats;
  }
  return out;
}

TEST(ForceLaw, PoissonBetaDoesNotMoveWithTheNumberOfContacts) {
  // one "packing" of 40 000 contacts whose P(f) falls faster than seed Eq. 1 beyond f = 2.5;
  // subsets of it, from 2 000 contacts to random halves, must give the beta of the whole set
  std::mt19937_64 rng(128000);
  const std::vector<double> pool = fasterThanExponentialTail(40000, rng);
  const auto whole = fitForceLaw(forceHistogram(pool, 0.1, 8.0), ForceLawFitOptions{}).fit;
  ASSERT_TRUE(whole && whole->converged);
  for (std::size_t size : {2000u, 5000u, 12000u, 20000u}) {
    const SubsampleBeta poisson = subsampleBeta(pool, size, 20, ForceLawFitOptions{}, rng);
    const SubsampleBeta chi2 = subsampleBeta(pool, size, 20, chiSquare(), rng);
    std::printf(
        "[subsets of 40000] n=%5zu poisson beta %.4f +- %.4f (whole %.4f); chi2 beta "
        "%.4f +- %.4f\n",
        size, poisson.beta, poisson.stderrBeta, whole->beta, chi2.beta, chi2.stderrBeta);
    EXPECT_LT(std::abs(poisson.beta - whole->beta), poisson.stderrBeta) << "n = " << size;
  }
  // random halves, one by one
  std::vector<double> shuffled = pool;
  for (int r = 0; r < 5; ++r) {
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    const std::vector<double> half(shuffled.begin(), shuffled.begin() + 20000);
    const auto fit = fitForceLaw(forceHistogram(half, 0.1, 8.0), ForceLawFitOptions{}).fit;
    ASSERT_TRUE(fit && fit->converged);
    EXPECT_LT(std::abs(fit->beta - whole->beta), fit->betaStderr) << "half " << r;
  }
}

TEST(ForceLaw, FitRejectsAWrongLaw) {
  // a narrow Gaussian peak at f = 2 is not seed Eq. 1: both methods must say so
  std::mt19937_64 rng(7);
  std::normal_distribution<double> peak(2.0, 0.4);
  std::vector<double> values;
  while (values.size() < 100000) {
    if (const double v = peak(rng); v >= 0.0) values.push_back(v);
  }
  const schema::ForceDistribution h = forceHistogram(values, 0.1, 8.0);
  const auto chi2 = fitForceLaw(h, chiSquare()).fit;
  ASSERT_TRUE(chi2.has_value());
  EXPECT_GT(chi2->reducedChiSquare, 10.0);
  const auto poisson = fitForceLaw(h, ForceLawFitOptions{}).fit;
  ASSERT_TRUE(poisson.has_value());
  EXPECT_GT(poisson->deviancePerDof, 10.0);
}

TEST(ForceLaw, TooFewSamplesOrBinsGiveNoFitAndAReason) {
  const schema::ForceDistribution tiny = forceHistogram({0.05, 0.15, 0.25}, 0.1, 8.0);
  const ForceLawFitAttempt poisson = fitForceLaw(tiny, ForceLawFitOptions{});
  EXPECT_FALSE(poisson.fit.has_value());
  EXPECT_EQ(poisson.skipped, "3 samples in the fit range, at least 100 needed");
  ForceLawFitOptions few = chiSquare();
  few.minSamples = 1;
  few.minCount = 1;
  const ForceLawFitAttempt chi2 = fitForceLaw(tiny, few);
  EXPECT_FALSE(chi2.fit.has_value());
  EXPECT_EQ(chi2.skipped, "3 bins hold >= 1 samples, at least 4 needed");
  ForceLawFitOptions narrow;
  narrow.minSamples = 1;
  narrow.fitMax = 0.3;
  EXPECT_EQ(fitForceLaw(tiny, narrow).skipped, "3 bins in the fit range, at least 4 needed");
}

TEST(ForceLaw, PartialSetFitStartsAtItsFirstPopulatedBin) {
  // samples only above f = 0.35: the empty bins below are not Poisson zeros
  const KnownLaw law = unitMeanLaw(0.65);
  std::mt19937_64 rng(55);
  ForceLawSampler sample(law.b, law.beta);
  std::vector<double> values;
  while (values.size() < 20000) {
    if (const double f = sample(rng); f >= 0.35) values.push_back(f);
  }
  const schema::ForceDistribution h = forceHistogram(values, 0.1, 8.0);
  ForceLawFitOptions options;
  options.fromFirstPopulatedBin = true;
  const auto fit = fitForceLaw(h, options).fit;
  ASSERT_TRUE(fit && fit->converged);
  EXPECT_NEAR(fit->fMin, 0.3, 1e-12);
  EXPECT_EQ(fit->bins, 77u);
  // from f = 0.4 on the set is seed Eq. 1 itself
  options.fitMin = 0.4;
  const auto above = fitForceLaw(h, options).fit;
  ASSERT_TRUE(above && above->converged);
  EXPECT_LT(std::abs(above->beta - law.beta), 2.0 * above->betaStderr);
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
  config.compute = StatisticsSelection::fromNames({"pfn", "pfn_partial"});
  const schema::Statistics stats = analyse(p, config);
  ASSERT_TRUE(stats.pfn && stats.pfn->fit);
  EXPECT_EQ(stats.pfn->fit->method, "poisson");
  EXPECT_FALSE(stats.pfn->partial.has_value());
  EXPECT_EQ(stats.pfn->samples, 100000u);
  EXPECT_EQ(stats.pfn->normalisation, "global");
  const schema::ForceLawFit& fit = *stats.pfn->fit;
  std::printf(
      "[fit via analyse] true a=%.4f b=%.4f beta=%.4f; fit a=%.4f+-%.4f b=%.4f+-%.4f "
      "beta=%.4f+-%.4f (beta error %.2f %%) deviance/dof=%.3f\n",
      law.a, law.b, law.beta, fit.a, fit.aStderr, fit.b, fit.bStderr, fit.beta, fit.betaStderr,
      100.0 * (fit.beta - law.beta) / law.beta, fit.deviancePerDof);
  EXPECT_LT(std::abs(fit.beta - law.beta) / law.beta, 0.03);
  EXPECT_LT(std::abs(fit.a - law.a), 2.0 * fit.aStderr);
  EXPECT_LT(std::abs(fit.b - law.b), 2.0 * fit.bStderr);
  EXPECT_NEAR(stats.pfn->meanForce, 3.7, 0.05);

  // the partial set: what F_n < m g = 1 left out, and the bulk mean force in m g
  std::size_t bulk = 0, below = 0;
  double sum = 0.0;
  const BulkRegion region = bulkRegion(p, config);
  for (const schema::Contact& c : p.contacts) {
    if (!region.contains(c.point)) continue;
    ++bulk;
    sum += c.normalForce[2];
    if (c.normalForce[2] < 1.0) ++below;
  }
  ASSERT_TRUE(stats.pfnPartial && stats.pfnPartial->partial);
  const schema::PartialCut& cut = *stats.pfnPartial->partial;
  EXPECT_EQ(cut.excluded, below);
  EXPECT_GT(below, 1000u);
  EXPECT_DOUBLE_EQ(cut.excludedFraction, static_cast<double>(below) / bulk);
  EXPECT_NEAR(cut.bulkMeanForce, sum / bulk, 1e-9);
  EXPECT_EQ(stats.pfnPartial->samples + below, bulk);
  ASSERT_TRUE(stats.pfnPartial->fit);
  EXPECT_GT(stats.pfnPartial->fit->fMin, 0.0);
}

}  // namespace
}  // namespace granular::analysis
