/// Studies of several series: their planning (memberships, shared jobs, identities, the field
/// of an error) and the memberships the report reads back.

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <filesystem>
#include <map>
#include <string>

#include "ApiRig.hpp"
#include "common/Metrics.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/ConfigError.hpp"
#include "http/Api.hpp"
#include "http/Report.hpp"
#include "jobs/JobManager.hpp"
#include "jobs/StudyPlanner.hpp"

namespace fs = std::filesystem;

namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

PlannerConfig config() { return PlannerConfig{"test-engine", 1, {}, GRANULAR_TEST_WORKER, {}}; }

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

namespace {

/// ApiRig with requests by path and stored results.
struct ReportRig : ApiRig {
  explicit ReportRig(const fs::path& dir) : ApiRig(dir, "test-engine") {}
  HttpResponse get(const std::string& path) {
    HttpRequest r;
    r.method = "GET";
    r.path = path;
    std::string route;
    return api.handle(r, route);
  }
  /// Stores a succeeded result whose packing block has this phi_bulk.
  void succeed(const std::string& job, double phi) {
    ASSERT_TRUE(store.markRunning(job, "local", 1));
    auto ingest = store.beginIngest(job);
    ASSERT_TRUE(ingest->commit(
        "succeeded", "{}", schema::jsonText(json::object{{"n", 100}, {"phi_bulk", phi}}), "{}"));
  }
};

}  // namespace

TEST(ReportApi, FiguresAndReportOfAStudyWithSeries) {
  const fs::path dir =
      fs::temp_directory_path() / ("granular-report-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    ReportRig rig(dir);
    HttpRequest post;
    post.method = "POST";
    post.path = "/v1/studies";
    post.body = kTwoSeries;
    std::string route;
    const HttpResponse created = rig.api.handle(post, route);
    ASSERT_EQ(created.status, 202) << created.body;
    const json::object study = json::parse(created.body).as_object();
    const std::string id(study.at("id").as_string());
    const json::array& jobs = study.at("jobs").as_array();
    ASSERT_EQ(jobs.size(), 6u);
    // friction mu = 0: two seeds with phi 0.60 and 0.62
    rig.succeed(std::string(jobs[0].at("id").as_string()), 0.60);
    rig.succeed(std::string(jobs[1].at("id").as_string()), 0.62);

    // the figures of the friction series are listed; Fig. 1 needs series this study lacks
    const json::value plots = json::parse(rig.get("/v1/studies/" + id + "/plots").body);
    const json::array& names = plots.at("plots").as_array();
    EXPECT_NE(std::find(names.begin(), names.end(), json::value("fig4")), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), json::value("fig3")), names.end());
    EXPECT_EQ(std::find(names.begin(), names.end(), json::value("fig1")), names.end());
    const HttpResponse fig4 = rig.get("/v1/studies/" + id + "/plots/fig4.svg");
    EXPECT_EQ(fig4.status, 200);
    EXPECT_EQ(fig4.contentType, "image/svg+xml");
    const HttpResponse fig1 = rig.get("/v1/studies/" + id + "/plots/fig1.svg");
    EXPECT_EQ(fig1.status, 409);
    EXPECT_NE(fig1.body.find("missing_series"), std::string::npos);
    EXPECT_NE(fig1.body.find("hertz, flat, cylinder"), std::string::npos) << fig1.body;
    EXPECT_EQ(rig.get("/v1/studies/" + id + "/plots/fig10.svg").status, 404);

    // the results group by series; the shared jobs count in both series
    const json::value results = json::parse(rig.get("/v1/studies/" + id + "/results").body);
    std::size_t sizeGroups = 0;
    for (const auto& g : results.at("groups").as_array()) {
      if (g.at("params").at("series") == "size") {
        ++sizeGroups;
        EXPECT_EQ(g.at("jobs").as_array().size(), 2u);
      }
    }
    EXPECT_EQ(sizeGroups, 2u);

    const HttpResponse report = rig.get("/v1/studies/" + id + "/report.json");
    ASSERT_EQ(report.status, 200) << report.body;
    const json::object r = json::parse(report.body).as_object();
    std::map<std::string, json::object> claims;
    for (const auto& c : r.at("claims").as_array())
      claims[std::string(c.at("id").as_string())] = c.as_object();
    // phi 0.61 +- 0.01 against the paper's 0.60
    const json::object& phi = claims.at("sec2.phi.mu0");
    EXPECT_EQ(phi.at("verdict"), "agrees");
    EXPECT_NEAR(phi.at("ours").at("mean").as_double(), 0.61, 1e-12);
    EXPECT_NEAR(phi.at("ours").at("standard_error").as_double(), 0.01, 1e-12);
    EXPECT_NE(std::string(claims.at("sec2.phi.mu0.5").at("reason").as_string()).find("not run yet"),
              std::string::npos);
    EXPECT_NE(std::string(claims.at("fig2.full.beta").at("reason").as_string()).find("\"flat\""),
              std::string::npos);
    for (const auto& f : r.at("figures").as_array()) {
      const std::string name(f.at("name").as_string());
      if (name == "fig1" || name == "fig2" || name == "fig13") {
        EXPECT_TRUE(f.at("svg").is_null()) << name;
        EXPECT_TRUE(f.at("reason").is_string()) << name;
      } else if (name == "fig4") {
        EXPECT_TRUE(f.at("svg").is_string());
      }
    }
    const HttpResponse html = rig.get("/v1/studies/" + id + "/report");
    EXPECT_EQ(html.status, 200);
    EXPECT_EQ(html.contentType, "text/html; charset=utf-8");
    EXPECT_NE(html.body.find("<section id=\"fig4\">"), std::string::npos);
    EXPECT_EQ(html.body.find("<script"), std::string::npos);
    EXPECT_EQ(rig.get("/v1/studies/0000000000000000/report").status, 404);
  }
  fs::remove_all(dir);
}
