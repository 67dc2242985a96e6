// The JSON mapping of the statistics: the API's names, null for NaN, round trip.

#include <gtest/gtest.h>

#include <random>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/statistics/PackingScalars.hpp"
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
  for (const char* key : {"method", "a", "b", "beta", "stderr", "deviance_per_dof",
                          "reduced_chi_square", "bins", "range"})
    EXPECT_TRUE(fit.contains(key)) << key;
  EXPECT_EQ(fit.at("method"), "poisson");
  EXPECT_FALSE(s.at("pfn").as_object().contains("partial"));
  EXPECT_FALSE(s.at("pfn").as_object().contains("fit_skipped"));
  const json::object& partial = s.at("pfn_partial").at("partial").as_object();
  for (const char* key : {"excluded", "excluded_fraction", "bulk_mean_force"})
    EXPECT_TRUE(partial.contains(key)) << key;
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

TEST(StatisticsJson, ASkippedFitIsNullWithItsReason) {
  schema::Statistics s = smallPileStatistics();
  s.pfn->fit.reset();
  s.pfn->fitSkipped = "35 samples in the fit range, at least 100 needed";
  const json::value v = json::parse(json::serialize(schema::toJson(s)));
  const json::object& pfn = v.at("statistics").at("pfn").as_object();
  EXPECT_TRUE(pfn.at("fit").is_null());
  EXPECT_EQ(pfn.at("fit_skipped"), "35 samples in the fit range, at least 100 needed");
  const schema::Statistics back = schema::statisticsFromJson(v);
  ASSERT_TRUE(back.pfn);
  EXPECT_FALSE(back.pfn->fit.has_value());
  EXPECT_EQ(back.pfn->fitSkipped, s.pfn->fitSkipped);
  ASSERT_TRUE(back.pfnPartial && back.pfnPartial->partial);
  EXPECT_EQ(back.pfnPartial->partial->excluded, s.pfnPartial->partial->excluded);
  EXPECT_DOUBLE_EQ(back.pfnPartial->partial->bulkMeanForce, s.pfnPartial->partial->bulkMeanForce);
  EXPECT_EQ(json::serialize(schema::toJson(back)), json::serialize(v));
}

/// v with every number as a double and true/false as 1/0 (how the seed aggregation reads them).
json::value asNumbers(const json::value& v) {
  if (v.is_bool()) return v.get_bool() ? 1.0 : 0.0;
  if (v.is_number()) return v.to_number<double>();
  if (v.is_array()) {
    json::array out;
    for (const json::value& x : v.get_array()) out.push_back(asNumbers(x));
    return out;
  }
  if (v.is_object()) {
    json::object out;
    for (const auto& [key, x] : v.get_object()) out[key] = asNumbers(x);
    return out;
  }
  return v;
}

/// The JSON a SampleField stands for (Missing as null).
json::value fieldJson(const SampleField& f) {
  switch (f.kind) {
    case SampleField::Kind::Missing:
      return nullptr;
    case SampleField::Kind::Number:
      return f.value;
    case SampleField::Kind::Text:
      return json::value(f.text);
    case SampleField::Kind::List: {
      json::array out;
      for (const SampleField& x : f.items) out.push_back(fieldJson(x));
      return out;
    }
    case SampleField::Kind::Object: {
      json::object out;
      for (const auto& [key, x] : f.members) out[key] = fieldJson(x);
      return out;
    }
  }
  return nullptr;
}

TEST(StatisticsJson, EachStatisticSamplesTheFieldsItsMappingWrites) {
  schema::Statistics s = smallPileStatistics();
  s.packing.run = schema::RunFacts{true, "kinetic", 2.5, 7};
  s.packing.meanOverlap = 0.001;
  const json::value v = schema::toJson(s);
  // names, order and values, field by field: the served aggregate depends on all three
  EXPECT_EQ(json::serialize(fieldJson(PackingScalarsStatistic::sample(s.packing))),
            json::serialize(asNumbers(v.at("packing"))));
  SampleField block = SampleField::object();
  for (const StatisticEntry* entry : statisticEntries()) entry->sample(s, block);
  EXPECT_EQ(json::serialize(fieldJson(block)), json::serialize(asNumbers(v.at("statistics"))));
  EXPECT_GE(block.members.size(), 8u);
  // a skipped fit: null and its reason, in both
  s.pfn->fit.reset();
  s.pfn->fitSkipped = "3 bins in the fit range, at least 4 needed";
  SampleField skipped = SampleField::object();
  for (const StatisticEntry* entry : statisticEntries()) entry->sample(s, skipped);
  EXPECT_EQ(json::serialize(fieldJson(skipped)),
            json::serialize(asNumbers(schema::toJson(s).at("statistics"))));
}

TEST(StatisticsJson, RunFactsAreReadFromThePackingBlock) {
  const schema::Statistics s = schema::statisticsFromJson(json::parse(
      R"({"packing": {"n": 3, "settled": false, "settle_criterion": "max_time", "time": 3,)"
      R"( "frozen": 2, "mean_overlap": 0.5}})"));
  ASSERT_TRUE(s.packing.run);
  EXPECT_FALSE(s.packing.run->settled);
  EXPECT_EQ(s.packing.run->settleCriterion, "max_time");
  EXPECT_DOUBLE_EQ(s.packing.run->time, 3.0);
  EXPECT_EQ(s.packing.run->frozen, 2u);
  EXPECT_FALSE(schema::statisticsFromJson(json::parse(R"({"packing": {"n": 3}})")).packing.run);
  EXPECT_THROW(schema::statisticsFromJson(json::parse(R"({"packing": {"settled": 1}})")),
               std::invalid_argument);
}

TEST(StatisticsJson, SeedAggregateAsServed) {
  SampleField a = SampleField::object();
  a.add("x", SampleField::count(1));
  a.add("c", SampleField::numbers({1.0, 2.0}));
  a.add("s", SampleField::textOf("same"));
  a.add("b", SampleField::flag(true));
  a.add("only", SampleField::count(1));
  a.add("gap", SampleField::numbers({1.0, schema::kNotANumber}));
  a.add("short", SampleField::numbers({1.0, 2.0}));
  a.add("differ", SampleField::textOf("one"));
  SampleField b = SampleField::object();
  b.add("differ", SampleField::textOf("two"));
  b.add("short", SampleField::numbers({1.0}));
  b.add("gap", SampleField::numbers({3.0, 4.0}));
  b.add("b", SampleField::flag(false));
  b.add("s", SampleField::textOf("same"));
  b.add("c", SampleField::numbers({3.0, 6.0}));
  b.add("x", SampleField::count(3));
  // keys in the first sample's order; stderr = sd / sqrt(n): sqrt(2) / sqrt(2) = 1
  EXPECT_EQ(
      json::serialize(schema::toJson(aggregateFields({&a, &b}))),
      R"({"x":{"mean":2E0,"stderr":1E0,"n":2},"c":{"mean":[2E0,4E0],"stderr":[1E0,2E0],"n":2},)"
      R"("s":"same","b":{"mean":5E-1,"stderr":5E-1,"n":2},)"
      R"("gap":[{"mean":2E0,"stderr":1E0,"n":2},null],"short":null,"differ":null})");
  EXPECT_EQ(json::serialize(schema::toJson(aggregateFields({&a}))).substr(0, 36),
            R"({"x":{"mean":1E0,"stderr":null,"n":1)");
  EXPECT_EQ(json::serialize(schema::toJson(aggregateFields({}))), "null");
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
