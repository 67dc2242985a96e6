/// Studies of several series: their planning (memberships, shared jobs, identities, the field
/// of an error) and the memberships the report reads back.

#include <gtest/gtest.h>

#include <boost/json.hpp>
#include <string>

#include "granular/schema/ConfigError.hpp"
#include "http/Report.hpp"
#include "jobs/StudyPlanner.hpp"

namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

PlannerConfig config() { return PlannerConfig{"test-engine", 1, {}, GRANULAR_TEST_WORKER}; }

/// The field of the ConfigError that planning `spec` throws ("" when it plans).
std::string errorField(const std::string& spec) {
  try {
    planStudyText(spec, config());
  } catch (const schema::ConfigError& e) {
    return e.field();
  }
  return "";
}

const char* kTwoSeries = R"({"name":"two","series":[
    {"name":"friction","base":{"scene":"periodic-flat","n":100,"box":[6,6]},
     "sweep":{"mu":[0,0.5],"seed":[1,2]}},
    {"name":"size","base":{"scene":"periodic-flat","box":[6,6],"mu":0.5},
     "sweep":{"n":[100,200],"seed":[1,2]}}],
  "analysis":{"fcut":2}})";

}  // namespace

TEST(SeriesPlanner, EachSeriesIsASweepAndSharedJobsRunOnce) {
  const StudyPlan plan = planStudyText(kTwoSeries, config());
  // 4 + 4 jobs, of which mu = 0.5 / n = 100 (2 seeds) are the same jobs
  ASSERT_EQ(plan.jobs.size(), 6u);
  EXPECT_EQ(plan.jobs[0].sweep, R"({"mu":0,"seed":1,"series":"friction"})");
  EXPECT_EQ(
      plan.jobs[2].sweep,
      R"({"also":[{"n":100,"seed":1,"series":"size"}],"mu":0.5,"seed":1,"series":"friction"})");
  EXPECT_EQ(plan.jobs[4].sweep, R"({"n":200,"seed":1,"series":"size"})");
  EXPECT_EQ(plan.sweptKeys, (std::vector<std::string>{"series", "mu", "seed", "n"}));
  for (const auto& job : plan.jobs) EXPECT_EQ(job.analysis, R"({"fcut":2})");
  // the shared jobs' memberships read back as one per series
  const auto memberships = membershipsOf(plan.jobs[3].sweep);
  ASSERT_EQ(memberships.size(), 2u);
  EXPECT_EQ(memberships[0].at("series"), "friction");
  EXPECT_FALSE(memberships[0].contains("also"));
  EXPECT_EQ(memberships[1].at("series"), "size");
  EXPECT_EQ(memberships[1].at("seed"), 2);
}

TEST(SeriesPlanner, IdentityDependsOnTheSeriesAndNotOnAPlainSpec) {
  const StudyPlan a = planStudyText(kTwoSeries, config());
  EXPECT_EQ(planStudyText(kTwoSeries, config()).study.id, a.study.id);
  // a series renamed is another study of the same jobs
  std::string renamed = kTwoSeries;
  renamed.replace(renamed.find("\"size\""), 6, "\"sizes\"");
  const StudyPlan b = planStudyText(renamed, config());
  EXPECT_NE(b.study.id, a.study.id);
  EXPECT_EQ(b.jobs[0].id, a.jobs[0].id);
  // one series of a base + sweep is not the plain study of that base + sweep
  const StudyPlan plain = planStudyText(
      R"({"name":"p","base":{"scene":"periodic-flat","n":100,"box":[6,6]},"sweep":{"seed":[1,2]}})",
      config());
  const StudyPlan single = planStudyText(
      R"({"name":"p","series":[{"name":"s","base":{"scene":"periodic-flat","n":100,"box":[6,6]},
          "sweep":{"seed":[1,2]}}]})",
      config());
  EXPECT_EQ(single.jobs[0].id, plain.jobs[0].id);
  EXPECT_NE(single.study.id, plain.study.id);
  EXPECT_EQ(plain.jobs[0].sweep, R"({"seed":1})");
}

TEST(SeriesPlanner, ErrorsNameTheFieldFromTheRoot) {
  const std::string head = R"({"series":[{"name":"a","base":{"n":100,"box":[6,6]}},)";
  EXPECT_EQ(errorField(head + R"({"name":"b","base":{"n":100,"box":[6,6]}},
                                 {"name":"c","base":{"n":-3,"box":[6,6]}}]})"),
            "series[2].base.n");
  EXPECT_EQ(errorField(head + R"({"name":"b","base":{"box":[6,6]},"sweep":{"n":[100,-1]}}]})"),
            "series[1].sweep.n");
  EXPECT_EQ(errorField(head + R"({"name":"b","base":{"n":100},"sweep":{"mu":0.5}}]})"),
            "series[1].sweep.mu");
  EXPECT_EQ(errorField(head + R"({"name":"a","base":{"n":100,"box":[6,6]}}]})"), "series[1].name");
  EXPECT_EQ(errorField(head + R"({"base":{"n":100,"box":[6,6]}}]})"), "series[1].name");
  EXPECT_EQ(errorField(head + R"({"name":"b c","base":{}}]})"), "series[1].name");
  EXPECT_EQ(errorField(head + R"({"name":"b","bsae":{}}]})"), "series[1].bsae");
  EXPECT_EQ(errorField(head + R"(3]})"), "series[1]");
  EXPECT_EQ(errorField(R"({"series":[]})"), "series");
  EXPECT_EQ(errorField(R"({"series":{"name":"a"}})"), "series");
  EXPECT_EQ(errorField(R"({"base":{"n":100},"series":[{"name":"a","base":{}}]})"), "base");
  EXPECT_EQ(errorField(R"({"kind":"speed-accuracy","series":[{"name":"a","base":{}}]})"), "series");
  // the engine's refusal of an unstable dt, named in the series it came from
  EXPECT_EQ(errorField(head + R"({"name":"b","base":{"n":100,"box":[6,6],"dt":0.01}}]})"),
            "series[1].base.dt");
  EXPECT_EQ(errorField(head + R"({"name":"b","base":{"n":100,"box":[6,6]},
                                 "sweep":{"dt":[1e-4,0.01]}}]})"),
            "series[1].sweep.dt");
  EXPECT_EQ(errorField(kTwoSeries), "");
}

TEST(SeriesPlanner, MembershipsOfAPlainRecordAreItself) {
  const auto one = membershipsOf(R"({"mu":0.5,"seed":1})");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].at("mu"), 0.5);
  EXPECT_EQ(membershipsOf("").size(), 1u);
  EXPECT_TRUE(membershipsOf("not json")[0].empty());
}
