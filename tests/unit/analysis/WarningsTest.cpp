// The warnings of a packing's statistics: a small or empty bulk, a frictionless pile below
// isostatic, a skipped or unconverged fit.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Warnings.hpp"

namespace granular::analysis {
namespace {

TEST(Warnings, NoneForALargeBulkWithFits) {
  schema::Statistics s;
  s.packing.bulkParticles = kMinReliableBulkParticles;
  s.pfn.emplace();
  s.pfn->fit.emplace();
  s.pfn->fit->converged = true;
  EXPECT_TRUE(statisticsWarnings(s, 0.5).empty());
}

TEST(Warnings, SmallBulkSkippedAndUnconvergedFits) {
  schema::Statistics s;
  s.packing.bulkParticles = 6;
  s.pfn.emplace();
  s.pfn->fitSkipped = "35 samples in the fit range, at least 100 needed";
  s.pfnWall.emplace();
  s.pfnWall->fit.emplace();
  s.pfnWall->fit->solverStatus = 5;
  EXPECT_EQ(statisticsWarnings(s, 0.5),
            (std::vector<std::string>{
                "bulk holds 6 particles (fewer than 100): phi_bulk and z_mean unreliable",
                "pfn fit skipped: 35 samples in the fit range, at least 100 needed",
                "pfn_wall fit did not converge (solver status 5)"}));
  s.packing.bulkParticles = 0;
  EXPECT_EQ(statisticsWarnings(s, 0.5).front(),
            "bulk region is empty: phi_bulk, z_mean and the bulk statistics are null");
}

TEST(Warnings, AFrictionlessPileBelowIsostaticWasStillRearranging) {
  schema::Statistics s;
  s.packing.bulkParticles = 3700;
  s.packing.zMeanNoRattlers = 5.872;  // a 5 000-particle mu = 0 pile stopped in an avalanche
  EXPECT_EQ(statisticsWarnings(s, 0.0),
            (std::vector<std::string>{
                "frictionless and below isostatic: z_mean_no_rattlers 5.87 < 6, fewer contacts "
                "than a rigid frictionless packing has: the pile was still rearranging when it "
                "was stopped"}));
  // with friction a packing is rigid with fewer contacts
  EXPECT_TRUE(statisticsWarnings(s, 0.5).empty());
  // at rest, in a lull between avalanches, above 6
  s.packing.zMeanNoRattlers = 6.068;
  EXPECT_TRUE(statisticsWarnings(s, 0.0).empty());
  // a bulk too small to tell gets only its own warning
  s.packing.bulkParticles = 6;
  s.packing.zMeanNoRattlers = 4.8;
  EXPECT_EQ(statisticsWarnings(s, 0.0).size(), 1u);
}

TEST(Warnings, ATinyPileHasItsFitSkippedWithAReason) {
  // 5 x 5 columns of 12 particles: the default 5 d margins leave 2 layers, 50 particles, and
  // 10 of the 35 contacts in the bulk
  schema::Packing p = testing::cubicLattice(5, 5, 12);
  for (int k = 5; k < 12; ++k) {
    for (int c = 0; c < 5; ++c) {
      const std::size_t a = static_cast<std::size_t>(25 * k + 5 * c);
      testing::addPairContact(p, a, a - 25, 1.0 + 0.1 * c, 0.0);
    }
  }
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"pfn"});
  const schema::Statistics stats = analyse(p, config);
  ASSERT_TRUE(stats.pfn.has_value());
  std::printf("[tiny pile] %zu bulk particles, %zu bulk contacts\n", stats.packing.bulkParticles,
              stats.pfn->samples);
  EXPECT_EQ(stats.pfn->samples, 10u);
  EXPECT_FALSE(stats.pfn->fit.has_value());
  const std::string reason =
      std::to_string(stats.pfn->samples) + " samples in the fit range, at least 100 needed";
  EXPECT_EQ(stats.pfn->fitSkipped, reason);
  const std::vector<std::string> warnings = statisticsWarnings(stats, 0.5);
  EXPECT_NE(std::find(warnings.begin(), warnings.end(), "pfn fit skipped: " + reason),
            warnings.end());
  EXPECT_LT(stats.packing.bulkParticles, kMinReliableBulkParticles);
}

}  // namespace
}  // namespace granular::analysis
