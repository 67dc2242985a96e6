// The JSON mapping of the statistics: the API's names, null for NaN, round trip.

#include <gtest/gtest.h>

#include <random>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace granular::analysis {
namespace {

namespace json = boost::json;

/// A small periodic pile with random contacts between lattice neighbours.
schema::Statistics smallPileStatistics() {
  schema::Packing p = testing::cubicLattice(12, 12, 20);
  std::mt19937_64 rng(8);
  std::exponential_distribution<double> exponential(1.0);
  const int n = 12;
  for (int k = 0; k + 1 < 20; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::size_t a = std::size_t((k * n + j) * n + i);
        const double depth = 20.0 - k;
        testing::addPairContact(p, a + n * n, a, depth * exponential(rng),
                                0.3 * depth * exponential(rng));
        testing::addPairContact(p, std::size_t((k * n + j) * n + (i + 1) % n), a,
                                depth * exponential(rng), 0.3 * depth * exponential(rng));
      }
    }
  }
  return analyse(p);
}

TEST(StatisticsJson, HasTheDesignNames) {
  const json::value v = schema::toJson(smallPileStatistics());
  const json::object& packing = v.at("packing").as_object();
  for (const char* key : {"n", "phi_bulk", "z_mean", "z_mean_no_rattlers", "height", "contacts",
                          "wall_contacts", "coulomb_fraction"})
    EXPECT_TRUE(packing.contains(key)) << key;
  const json::object& s = v.at("statistics").as_object();
  for (const char* key : {"pfn", "pfn_partial", "pft", "force_correlation", "contact_rdf",
                          "contact_angles", "networks", "phi_profile"})
    EXPECT_TRUE(s.contains(key)) << key;
  const json::object& fit = s.at("pfn").at("fit").as_object();
  for (const char* key : {"a", "b", "beta", "stderr", "reduced_chi_square", "range"})
    EXPECT_TRUE(fit.contains(key)) << key;
  for (const char* key : {"a", "b", "beta"})
    EXPECT_TRUE(fit.at("stderr").as_object().contains(key));
  for (const char* key : {"f", "p"}) EXPECT_TRUE(s.at("pfn").as_object().contains(key));
  for (const char* key : {"r", "normal", "tangential"})
    EXPECT_TRUE(s.at("force_correlation").as_object().contains(key));
  for (const char* key : {"r", "g"}) EXPECT_TRUE(s.at("contact_rdf").as_object().contains(key));
  for (const char* key : {"theta_deg", "all", "strong", "fcut"})
    EXPECT_TRUE(s.at("contact_angles").as_object().contains(key));
  for (const char* key :
       {"fcut", "contacts_above", "force_above", "coordination", "mean_cluster_size"})
    EXPECT_TRUE(s.at("networks").as_object().contains(key));
  for (const char* key : {"z", "phi"}) EXPECT_TRUE(s.at("phi_profile").as_object().contains(key));
  EXPECT_FALSE(s.contains("pfn_wall"));
}

TEST(StatisticsJson, NaNIsNullAndTheTextIsValidJson) {
  schema::Statistics s;
  s.packing.phiBulk = schema::kNotANumber;
  const std::string text = json::serialize(schema::toJson(s));
  EXPECT_NE(text.find("\"phi_bulk\":null"), std::string::npos) << text;
  EXPECT_NO_THROW(json::parse(text));
}

TEST(StatisticsJson, RoundTrip) {
  const schema::Statistics s = smallPileStatistics();
  const json::value v = json::parse(json::serialize(schema::toJson(s)));
  const schema::Statistics back = schema::statisticsFromJson(v);
  EXPECT_EQ(json::serialize(schema::toJson(back)), json::serialize(v));
  ASSERT_TRUE(back.pfn && back.pfn->fit);
  EXPECT_DOUBLE_EQ(back.pfn->fit->beta, s.pfn->fit->beta);
  EXPECT_EQ(back.networks->largestCluster, s.networks->largestCluster);
  EXPECT_THROW(schema::statisticsFromJson(json::parse(R"({"packing": {"phi_bulk": "x"}})")),
               std::invalid_argument);
}

TEST(StatisticsJson, AggregateIsNestedByPath) {
  const schema::Statistics s = smallPileStatistics();
  const json::value v = schema::toJson(aggregate({s, s}));
  EXPECT_EQ(v.at("samples").as_uint64(), 2u);
  EXPECT_DOUBLE_EQ(v.at("packing").at("phi_bulk").at("mean").as_double(), s.packing.phiBulk);
  EXPECT_DOUBLE_EQ(v.at("packing").at("phi_bulk").at("stderr").as_double(), 0.0);
  EXPECT_TRUE(v.at("pfn").at("f").is_array());
  EXPECT_TRUE(v.at("pfn").at("p").at("mean").is_array());
  EXPECT_TRUE(v.at("pfn").at("fit").at("beta").at("mean").is_double());
  const json::value sw = schema::toJson(sweep("mu", {{0.5, {s}}}));
  EXPECT_EQ(sw.at("parameter").as_string(), "mu");
  EXPECT_EQ(sw.at("aggregates").as_array().size(), 1u);
}

}  // namespace
}  // namespace granular::analysis
