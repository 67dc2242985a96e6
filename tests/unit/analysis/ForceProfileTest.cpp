// force_profile: the mean normal force per depth slab on a synthetic packing with a known
// answer, its JSON round trip, its picture and its config.

#include <gtest/gtest.h>

#include <cmath>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/analysis/statistics/ForceProfile.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace granular::analysis {
namespace {

/// Slabs 0..4 (width 1 above the base z = 0) hold four contacts each with |F_n| = (s + 1) x
/// {1, 2, 3, 2}; slab 5 is empty; slab 6 holds one contact with |F_n| = 6. The mean of all
/// 21 contacts is F̄ = (8 x 15 + 6) / 21 = 6.
schema::Packing slabPacking() {
  schema::Packing p = testing::cubicLattice(12, 12, 8);
  const double pattern[] = {1.0, 2.0, 3.0, 2.0};
  for (int s = 0; s < 5; ++s) {
    for (int k = 0; k < 4; ++k)
      testing::addSyntheticContact(p, {0.5 + k, 1.5, s + 0.5}, {0.0, 0.0, 1.0},
                                   (s + 1) * pattern[k], 0.0);
  }
  testing::addSyntheticContact(p, {2.5, 2.5, 6.5}, {0.0, 0.0, 1.0}, 6.0, 0.0);
  return p;
}

TEST(ForceProfile, MeanAndStandardErrorPerSlab) {
  const std::optional<schema::ForceProfile> profile =
      ForceProfileStatistic(AnalysisConfig{}).compute(slabPacking());
  ASSERT_TRUE(profile.has_value());
  EXPECT_DOUBLE_EQ(profile->meanForce, 6.0);
  EXPECT_DOUBLE_EQ(profile->slabWidth, 1.0);
  ASSERT_EQ(profile->z.size(), 7u);
  for (int s = 0; s < 5; ++s) {
    SCOPED_TRACE(s);
    EXPECT_DOUBLE_EQ(profile->z[s], s + 0.5);
    EXPECT_EQ(profile->counts[s], 4u);
    EXPECT_NEAR(profile->fMean[s], (s + 1) / 3.0, 1e-12);
    // sample sd of (s + 1)/6 x {1, 2, 3, 2} is (s + 1)/6 sqrt(2/3); over sqrt(4)
    EXPECT_NEAR(profile->fStderr[s], (s + 1) / 6.0 * std::sqrt(2.0 / 3.0) / 2.0, 1e-12);
  }
  EXPECT_EQ(profile->counts[5], 0u);
  EXPECT_TRUE(std::isnan(profile->fMean[5]));
  EXPECT_EQ(profile->counts[6], 1u);
  EXPECT_DOUBLE_EQ(profile->fMean[6], 1.0);
  EXPECT_TRUE(std::isnan(profile->fStderr[6]));
}

TEST(ForceProfile, SlabWidthIsTheConfiguredOne) {
  AnalysisConfig config;
  config.slabWidth = 2.0;
  const auto profile = ForceProfileStatistic(config).compute(slabPacking());
  ASSERT_TRUE(profile.has_value());
  ASSERT_EQ(profile->z.size(), 4u);  // [0,2) [2,4) [4,6) [6,8)
  EXPECT_DOUBLE_EQ(profile->z[1], 3.0);
  EXPECT_EQ(profile->counts[0], 8u);
  // slabs 0 and 1 of width 1: (1 + 2) x 8 / 8 / 6 = 0.5
  EXPECT_NEAR(profile->fMean[0], 0.5, 1e-12);
  EXPECT_EQ(profile->counts[3], 1u);
}

TEST(ForceProfile, IsPartOfAnalyseItsJsonAndItsPicture) {
  const schema::Packing p = slabPacking();
  const schema::Statistics stats = analyse(p);
  ASSERT_TRUE(schema::forceProfileIn(stats).has_value());
  const boost::json::value v = schema::toJson(stats);
  const boost::json::object& block = v.at("statistics").at("force_profile").as_object();
  EXPECT_TRUE(block.at("f_mean").as_array()[5].is_null());
  const schema::Statistics back = schema::statisticsFromJson(v);
  ASSERT_TRUE(schema::forceProfileIn(back).has_value());
  EXPECT_EQ(schema::forceProfileIn(back)->counts, schema::forceProfileIn(stats)->counts);
  EXPECT_NEAR(schema::forceProfileIn(back)->fMean[2], 1.0, 1e-12);
  bool drawn = false;
  for (const Picture& picture : drawPlots(p, stats)) {
    if (picture.name != "force_profile") continue;
    drawn = true;
    EXPECT_NE(picture.svg.find("<svg"), std::string::npos);
    EXPECT_NE(picture.svg.find("</svg>"), std::string::npos) << "not finished";
    EXPECT_NE(picture.svg.find("<text"), std::string::npos) << "no labels";
  }
  EXPECT_TRUE(drawn);
  AnalysisConfig none;
  none.compute = StatisticsSelection::fromNames({"pfn"});
  EXPECT_FALSE(schema::forceProfileIn(analyse(p, none)).has_value());
}

TEST(ForceProfile, RejectsABadSlabWidth) {
  AnalysisConfig config;
  config.slabWidth = 0.0;
  try {
    ForceProfileStatistic statistic(config);
    ADD_FAILURE() << "slabWidth = 0 accepted";
  } catch (const StatisticConfigError& e) {
    EXPECT_EQ(e.field(), "slabWidth");
    EXPECT_NE(std::string(e.what()).find("slabWidth = 0 must be > 0"), std::string::npos);
  }
}

}  // namespace
}  // namespace granular::analysis
