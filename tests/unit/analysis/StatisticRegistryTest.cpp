// The registry of statistics: every statistic listed once, with both halves (math and JSON),
// and each statistic's config rejecting a bad value by naming the field and the value.

#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <set>
#include <string>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Statistic.hpp"
#include "granular/schema/StatisticJson.hpp"

namespace granular::analysis {
namespace {

TEST(StatisticRegistry, ListsEveryStatisticOnceWithBothHalves) {
  const auto& entries = statisticEntries();
  const auto& json = schema::statisticJsonEntries();
  ASSERT_EQ(entries.size(), json.size());
  std::set<std::string> names;
  for (std::size_t k = 0; k < entries.size(); ++k) {
    EXPECT_TRUE(names.insert(entries[k]->name).second) << entries[k]->name << " twice";
    EXPECT_EQ(std::string(entries[k]->name), json[k]->name);
    EXPECT_EQ(findStatistic(entries[k]->name), entries[k]);
  }
  for (const char* name : {"pfn", "pfn_partial", "pft", "pfn_base", "pfn_wall", "force_correlation",
                           "contact_rdf", "contact_angles", "networks", "phi_profile"})
    EXPECT_TRUE(names.count(name)) << name;
  EXPECT_EQ(findStatistic("nonsense"), nullptr);
}

/// For each registered statistic: a config it must reject, the field it must name and the
/// value that must appear in the message.
struct BadConfig {
  std::function<void(AnalysisConfig&)> spoil;
  std::string field;
  std::string value;
};

const std::map<std::string, BadConfig>& badConfigs() {
  static const std::map<std::string, BadConfig> cases = {
      {"pfn", {[](AnalysisConfig& c) { c.forceBinWidth = -0.5; }, "forceBinWidth", "-0.5"}},
      {"pfn_partial", {[](AnalysisConfig& c) { c.forceMax = 0.0; }, "forceMax", "0"}},
      {"pft", {[](AnalysisConfig& c) { c.fitMax = -1.0; }, "fitMax", "-1"}},
      {"pfn_base", {[](AnalysisConfig& c) { c.fitMinCount = 0; }, "fitMinCount", "0"}},
      {"pfn_wall", {[](AnalysisConfig& c) { c.fitMin = -2.0; }, "fitMin", "-2"}},
      {"force_correlation", {[](AnalysisConfig& c) { c.rMax = -3.0; }, "rMax", "-3"}},
      {"contact_rdf", {[](AnalysisConfig& c) { c.rBinWidth = 9.0; }, "rBinWidth", "9"}},
      {"contact_angles",
       {[](AnalysisConfig& c) { c.angleBinWidthDeg = 7.0; }, "angleBinWidthDeg", "7"}},
      {"networks",
       {[](AnalysisConfig& c) {
          c.fcutGrid = {0.0, -0.25};
        },
        "fcutGrid[]", "-0.25"}},
      {"phi_profile",
       {[](AnalysisConfig& c) { c.profileBinWidth = -0.2; }, "profileBinWidth", "-0.2"}},
      {"force_profile", {[](AnalysisConfig& c) { c.slabWidth = -1.5; }, "slabWidth", "-1.5"}},
  };
  return cases;
}

TEST(StatisticRegistry, EachConfigRejectsABadValueNamingFieldAndValue) {
  for (const StatisticEntry* entry : statisticEntries()) {
    SCOPED_TRACE(entry->name);
    const auto it = badConfigs().find(entry->name);
    ASSERT_NE(it, badConfigs().end()) << "no bad-config case for " << entry->name;
    EXPECT_NO_THROW(entry->validate(AnalysisConfig{}));
    AnalysisConfig bad;
    it->second.spoil(bad);
    try {
      entry->validate(bad);
      ADD_FAILURE() << "accepted a bad " << it->second.field;
    } catch (const StatisticConfigError& e) {
      EXPECT_EQ(e.field(), it->second.field);
      const std::string message = e.what();
      EXPECT_NE(message.find(it->second.field + " = " + it->second.value), std::string::npos)
          << message;
    }
    // the whole config and analyse() reject it as std::invalid_argument
    EXPECT_THROW(bad.validate(), std::invalid_argument);
    EXPECT_THROW(analyse(testing::cubicLattice(4, 4, 4), bad), std::invalid_argument);
  }
}

TEST(StatisticRegistry, SelectionByRegisteredName) {
  AnalysisConfig config;
  config.compute = StatisticsSelection::fromNames({"networks"});
  const schema::Statistics s = analyse(testing::cubicLattice(6, 6, 8), config);
  EXPECT_TRUE(s.networks.has_value());
  EXPECT_FALSE(s.pfn.has_value());
  EXPECT_FALSE(s.phiProfile.has_value());
  EXPECT_TRUE(StatisticsSelection::all().wants("anything registered later"));
  EXPECT_FALSE(StatisticsSelection::none().wants("pfn"));
}

}  // namespace
}  // namespace granular::analysis
