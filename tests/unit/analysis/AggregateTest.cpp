// Study-level aggregation: mean and standard error over seeds on a common grid; sweeps.

#include <gtest/gtest.h>

#include <cmath>

#include "granular/analysis/Aggregate.hpp"

namespace granular::analysis {
namespace {

schema::Statistics sample(double phi, double beta, std::vector<double> f, std::vector<double> p) {
  schema::Statistics s;
  s.packing.phiBulk = phi;
  schema::ForceDistribution d;
  d.f = std::move(f);
  d.p = std::move(p);
  d.fit = schema::ForceLawFit{};
  d.fit->beta = beta;
  s.pfn = d;
  return s;
}

TEST(Aggregate, MeanAndStandardErrorOfScalarsAndCurves) {
  const std::vector<schema::Statistics> seeds{sample(0.60, 1.3, {0.5, 1.5}, {1.0, 0.2}),
                                              sample(0.62, 1.5, {0.5, 1.5}, {0.8, 0.4}),
                                              sample(0.61, 1.4, {0.5, 1.5}, {0.9, 0.3})};
  const schema::StatisticsAggregate a = aggregate(seeds);
  EXPECT_EQ(a.samples, 3u);
  const schema::AggregatedScalar& phi = a.scalars.at("packing.phi_bulk");
  EXPECT_NEAR(phi.mean, 0.61, 1e-12);
  EXPECT_NEAR(phi.standardError, 0.01 / std::sqrt(3.0), 1e-12);  // sd 0.01
  EXPECT_EQ(phi.samples, 3u);
  EXPECT_NEAR(a.scalars.at("pfn.fit.beta").mean, 1.4, 1e-12);
  const schema::AggregatedCurve& p = a.curves.at("pfn.p");
  EXPECT_EQ(p.xName, "f");
  EXPECT_EQ(p.x, (std::vector<double>{0.5, 1.5}));
  EXPECT_NEAR(p.mean[0], 0.9, 1e-12);
  EXPECT_NEAR(p.standardError[1], 0.1 / std::sqrt(3.0), 1e-12);
}

TEST(Aggregate, DifferentGridsAreInterpolatedOntoTheLongest) {
  const std::vector<schema::Statistics> seeds{sample(0.6, 1.4, {0.0, 1.0, 2.0}, {1.0, 2.0, 3.0}),
                                              sample(0.6, 1.4, {0.0, 2.0}, {3.0, 5.0})};
  const schema::StatisticsAggregate a = aggregate(seeds);
  const schema::AggregatedCurve& p = a.curves.at("pfn.p");
  ASSERT_EQ(p.x.size(), 3u);
  EXPECT_NEAR(p.mean[1], (2.0 + 4.0) / 2.0, 1e-12);  // the second sample at 1.0 is 4.0
  EXPECT_EQ(p.samples[1], 2u);
}

TEST(Aggregate, NaNAndMissingValuesAreSkipped) {
  std::vector<schema::Statistics> seeds{sample(0.6, 1.4, {0.5}, {1.0}),
                                        sample(std::nan(""), 1.6, {0.5}, {3.0})};
  seeds[1].pfn->fit.reset();
  const schema::StatisticsAggregate a = aggregate(seeds);
  EXPECT_EQ(a.scalars.at("packing.phi_bulk").samples, 1u);
  EXPECT_TRUE(std::isnan(a.scalars.at("packing.phi_bulk").standardError));
  EXPECT_EQ(a.scalars.at("pfn.fit.beta").samples, 1u);
  EXPECT_DOUBLE_EQ(a.curves.at("pfn.p").mean[0], 2.0);
}

TEST(Aggregate, SweepIsSortedByValue) {
  const schema::ParameterSweep s =
      sweep("mu", {{0.5, {sample(0.58, 1.3, {0.5}, {1.0})}},
                   {0.0, {sample(0.63, 1.6, {0.5}, {0.5}), sample(0.64, 1.6, {0.5}, {0.7})}}});
  EXPECT_EQ(s.parameter, "mu");
  EXPECT_EQ(s.values, (std::vector<double>{0.0, 0.5}));
  EXPECT_EQ(s.aggregates[0].samples, 2u);
  EXPECT_NEAR(s.aggregates[0].curves.at("pfn.p").mean[0], 0.6, 1e-12);
}

TEST(Aggregate, AMissingNumberNullsTheFieldOrIsSkipped) {
  const SampleField one = SampleField::number(1.0);
  const SampleField three = SampleField::count(3);
  const SampleField missing = SampleField::number(std::nan(""));
  const schema::AggregatedField served = aggregateFields({&one, &missing, &three});
  EXPECT_EQ(served.kind, schema::AggregatedField::Kind::Null);
  const schema::AggregatedField skipped =
      aggregateFields({&one, &missing, &three}, MissingValues::Skip);
  ASSERT_EQ(skipped.kind, schema::AggregatedField::Kind::Scalar);
  EXPECT_EQ(skipped.samples, 2u);
  EXPECT_DOUBLE_EQ(skipped.mean, 2.0);
  ASSERT_TRUE(skipped.standardError);
  EXPECT_DOUBLE_EQ(*skipped.standardError, 1.0);  // sd sqrt(2) / sqrt(2)
  const schema::AggregatedField single = aggregateFields({&one});
  EXPECT_FALSE(single.standardError);
}

TEST(Aggregate, LinearInterpolation) {
  EXPECT_DOUBLE_EQ(interpolateLinear({0, 1, 2}, {0, 10, 40}, 1.5), 25.0);
  EXPECT_TRUE(std::isnan(interpolateLinear({0, 1}, {0, 1}, 1.5)));
}

}  // namespace
}  // namespace granular::analysis
