/// Router, planner, aggregation and API handlers without sockets.

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>
#include <chrono>

#include <boost/json.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "ApiRig.hpp"
#include "executors/Executor.hpp"
#include "executors/SlurmExecutor.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobResultJson.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/PackingTables.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"
#include "http/Api.hpp"
#include "http/Router.hpp"
#include "http/StudyCache.hpp"
#include "jobs/JobManager.hpp"
#include "jobs/ResultIngestor.hpp"
#include "jobs/Sha256.hpp"
#include "jobs/SpeedAccuracy.hpp"
#include "jobs/StudyPlanner.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

HttpRequest get(const std::string& path) {
  HttpRequest r;
  r.method = "GET";
  r.path = path;
  return r;
}

HttpRequest postStudyRequest(const std::string& body) {
  HttpRequest r;
  r.method = "POST";
  r.path = "/v1/studies";
  r.body = body;
  return r;
}

/// The two-seed study the cache tests submit: {id, its first job's id}.
std::pair<std::string, std::string> submitTwoSeeds(Api& api) {
  std::string route;
  const auto created = json::parse(
      api.handle(postStudyRequest(R"({"base":{"n":100,"box":[6,6]},"sweep":{"seed":[1,2]}})"),
                 route)
          .body);
  return {std::string(created.at("id").as_string()),
          std::string(created.at("jobs").as_array()[0].at("id").as_string())};
}

HttpResponse ok(const std::string& text) {
  HttpResponse r;
  r.body = text;
  return r;
}

std::string errorField(const HttpResponse& r) {
  const auto v = json::parse(r.body);
  const auto* field = v.at("error").as_object().if_contains("field");
  return field ? std::string(field->as_string()) : "";
}

}  // namespace

TEST(Router, MatchesCapturesAndSuffixes) {
  Router router;
  router.add("GET", "/v1/jobs/{id}",
             [](const HttpRequest&, const PathParams& p) { return ok("job " + p.at("id")); });
  router.add("GET", "/v1/jobs/{id}/plots/{name}.svg", [](const HttpRequest&, const PathParams& p) {
    return ok(p.at("id") + "/" + p.at("name"));
  });
  router.add("POST", "/v1/jobs/{id}/cancel",
             [](const HttpRequest&, const PathParams&) { return ok("cancel"); });
  std::string route;
  EXPECT_EQ(router.route(get("/v1/jobs/abc"), &route).body, "job abc");
  EXPECT_EQ(route, "/v1/jobs/{id}");
  EXPECT_EQ(router.route(get("/v1/jobs/abc/plots/pfn.svg")).body, "abc/pfn");
  EXPECT_EQ(router.route(get("/v1/jobs/abc/plots/pfn.png")).status, 404);
  EXPECT_EQ(router.route(get("/v1/jobs/abc/plots/.svg")).status, 404);
  const auto notAllowed = router.route(get("/v1/jobs/abc/cancel"));
  EXPECT_EQ(notAllowed.status, 405);
  ASSERT_EQ(notAllowed.headers.size(), 1u);
  EXPECT_EQ(notAllowed.headers[0].second, "POST");
  EXPECT_EQ(router.route(get("/v1/nothing"), &route).status, 404);
  EXPECT_EQ(route, "unmatched");
  EXPECT_EQ(router.route(get("//v1//jobs/abc/")).body, "job abc");
}

TEST(Security, ConstantTimeEquals) {
  EXPECT_TRUE(constantTimeEquals("token", "token"));
  EXPECT_FALSE(constantTimeEquals("token", "tokem"));
  EXPECT_FALSE(constantTimeEquals("token", "token2"));
  EXPECT_FALSE(constantTimeEquals("", "x"));
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex(std::string(1000, 'a')).substr(0, 16), "41edece42d63e8d9");
}

TEST(Sha256, IdentityHashesOfExistingSpecsAreUnchanged) {
  // the job and study identities of client/examples/quickstart-study.json and of
  // tests/regression/specs/cylinder.json (as a study base, run on LAMMPS), as stored jobs have them
  PlannerConfig config{"0.1.0", 1, {}, GRANULAR_TEST_WORKER, {}};
  const auto quickstart = planStudyText(
      R"({"name":"quickstart-friction","base":{"scene":"periodic-rough","n":800,"box":[6,6],
          "law":"hooke","mu":0.5,"seed":1,"settle":{"max_time":30}},
          "sweep":{"mu":[0.0,0.5],"seed":[1,2]},"analysis":{"fcut":2.0}})",
      config);
  ASSERT_EQ(quickstart.jobs.size(), 4u);
  EXPECT_EQ(quickstart.jobs[0].hash,
            "3d89c245a4d08ba780ed661d79149942e555494c001e3e513be2ff6a711d51b3");
  EXPECT_EQ(quickstart.jobs[3].hash,
            "844a633a4e7a85540febe405ce3b261409060a9fc8ba640b0997d4413b604443");
  EXPECT_EQ(quickstart.study.id, "dd51a515fe2a81ad");
  const auto cylinder = planStudyText(
      R"({"base":{"scene":"cylinder","n":600,"diameter":8,"mu":0.3,"seed":7,
          "settle":{"max_time":12},"engine":"lammps","threads":2}})",
      config);
  ASSERT_EQ(cylinder.jobs.size(), 1u);
  EXPECT_EQ(cylinder.jobs[0].hash,
            "cd0b08354eebaed0277ff031af5eb99ad7ff221dd8dc50465d7bf555486db64a");
  EXPECT_EQ(cylinder.study.id, "281dc57e1b09475e");
  EXPECT_EQ(
      cylinder.jobs[0].params,
      R"({"diameter":8,"dt":1e-04,"engine":"lammps","fill":0.3,"gamma_n":50,"gamma_t":0,)"
      R"("kn":2e+05,"kt":57142.85714285714,"law":"hooke","mu":0.3,"n":600,"scene":"cylinder",)"
      R"("seed":7,"settle":{"hold_steps":1000,"ke_ratio":1e-08,"max_displacement":1e-04,)"
      R"("max_time":12,"structural_ke_ratio":1e-05,"window_steps":20000},"threads":2})");
  EXPECT_EQ(quickstart.jobs[0].analysis, R"({"fcut":2})");
  // naming the fit method is a different analysis, hence a different job
  const auto chi2 = planStudyText(
      R"({"base":{"scene":"cylinder","n":600,"diameter":8,"mu":0.3,"seed":7,
          "settle":{"max_time":12},"engine":"lammps","threads":2},
          "analysis":{"fit_method":"chi2"}})",
      config);
  ASSERT_EQ(chi2.jobs.size(), 1u);
  EXPECT_NE(chi2.jobs[0].hash, cylinder.jobs[0].hash);
  EXPECT_EQ(chi2.jobs[0].analysis, R"({"fit_method":"chi2"})");
}

TEST(JobSpecJson, TheEnergyCriterionIsInTheCanonicalTextOnlyWhereItDiffersFromTheDefault) {
  const auto text = [](const std::string& settle) {
    return schema::canonicalJson(
        schema::jobSpecFromJsonText(R"({"n":600,"settle":{)" + settle + "}}").resolved());
  };
  EXPECT_EQ(text(R"("max_time":12)").find("pe_"), std::string::npos);
  EXPECT_EQ(text(R"("max_time":12,"pe_ratio":1e-06,"pe_hold_steps":50000)"),
            text(R"("max_time":12)"));
  const std::string named = text(R"("max_time":12,"pe_ratio":1e-07,"pe_hold_steps":30000)");
  EXPECT_NE(named.find(R"("pe_hold_steps":30000)"), std::string::npos) << named;
  EXPECT_NE(named.find(R"("pe_ratio":1e-07)"), std::string::npos) << named;
  // and it reads back to the same spec
  EXPECT_EQ(schema::canonicalJson(schema::jobSpecFromJsonText(named).resolved()), named);
  EXPECT_THROW(text(R"("pe_ratio":0)"), schema::ConfigError);
  EXPECT_THROW(text(R"("pe_hold_steps":0)"), schema::ConfigError);
}

TEST(StudyPlanner, ExpandsTheCartesianProduct) {
  PlannerConfig config{"test-engine", 2, {}, GRANULAR_TEST_WORKER, {}};
  const auto plan = planStudyText(
      R"({"name":"s","base":{"scene":"periodic-flat","n":100,"box":[6,6]},
          "sweep":{"mu":[0,0.1,0.5],"seed":[1,2]}})",
      config);
  ASSERT_EQ(plan.jobs.size(), 6u);
  EXPECT_EQ(plan.jobs[0].sweep, R"({"mu":0,"seed":1})");
  EXPECT_EQ(plan.jobs[1].sweep, R"({"mu":0,"seed":2})");
  EXPECT_EQ(plan.jobs[5].sweep, R"({"mu":0.5,"seed":2})");
  EXPECT_NE(plan.jobs[0].params.find("\"threads\":2"), std::string::npos);
  EXPECT_EQ(plan.jobs[0].id.size(), kIdLength);
  EXPECT_EQ(plan.jobs[0].id, plan.jobs[0].hash.substr(0, kIdLength));
}

TEST(StudyPlanner, IdentityIgnoresNumberSpellingButNotEngineVersion) {
  PlannerConfig config{"v1", 1, {}, GRANULAR_TEST_WORKER, {}};
  const auto a = planStudyText(R"({"base":{"mu":0.64,"n":100,"box":[6,6]}})", config);
  const auto b = planStudyText(R"({"base":{"mu":6.4E-1,"n":1e2,"box":[6.0,6]}})", config);
  EXPECT_EQ(a.jobs[0].hash, b.jobs[0].hash);
  EXPECT_EQ(a.study.id, b.study.id);
  const auto c = planStudyText(R"({"base":{"mu":0.64,"n":100,"box":[6,6]}})",
                               PlannerConfig{"v2", 1, {}, GRANULAR_TEST_WORKER, {}});
  EXPECT_NE(a.jobs[0].hash, c.jobs[0].hash);
  const auto d =
      planStudyText(R"({"base":{"mu":0.64,"n":100,"box":[6,6]},"analysis":{"fcut":3}})", config);
  EXPECT_NE(a.jobs[0].hash, d.jobs[0].hash);
}

TEST(StudyPlanner, ErrorsNameTheField) {
  PlannerConfig config{"v1", 1, {}, GRANULAR_TEST_WORKER, {}};
  auto fieldOf = [&](const std::string& text) {
    try {
      planStudyText(text, config);
    } catch (const schema::ConfigError& e) {
      return e.field();
    } catch (const JsonSyntaxError&) {
      return std::string("<json>");
    }
    return std::string("<none>");
  };
  EXPECT_EQ(fieldOf(R"({"base":{"mu":-1}})"), "base.mu");
  EXPECT_EQ(fieldOf(R"({"sweep":{"mu":[0.1,-1]}})"), "sweep.mu");
  EXPECT_EQ(fieldOf(R"({"base":{"settle":{"max_time":0}}})"), "base.settle.max_time");
  EXPECT_EQ(fieldOf(R"({"extra":1})"), "extra");
  EXPECT_EQ(fieldOf(R"({"base":)"), "<json>");
  EXPECT_EQ(fieldOf(R"({"base":{}})"), "<none>");
  EXPECT_EQ(fieldOf(R"({"base":{"engine":"gromacs"}})"), "base.engine");
  // a scene LAMMPS cannot model identically is refused at submission
  EXPECT_EQ(fieldOf(R"({"base":{"engine":"lammps","scene":"cylinder","law":"hertz"}})"),
            "base.engine");
  EXPECT_EQ(fieldOf(R"({"base":{"engine":"lammps","scene":"cylinder"}})"), "<none>");
}

TEST(StudyPlanner, EngineIsPartOfTheIdentityButItsDefaultIsNot) {
  PlannerConfig config{"v1", 1, {}, GRANULAR_TEST_WORKER, {}};
  const auto plain = planStudyText(R"({"base":{"n":100,"box":[6,6]}})", config);
  const auto granular =
      planStudyText(R"({"base":{"n":100,"box":[6,6],"engine":"granular"}})", config);
  const auto lammps = planStudyText(R"({"base":{"n":100,"box":[6,6],"engine":"lammps"}})", config);
  EXPECT_EQ(plain.jobs[0].hash, granular.jobs[0].hash);  // jobs made before the field keep theirs
  EXPECT_EQ(plain.jobs[0].params.find("engine"), std::string::npos);
  EXPECT_NE(plain.jobs[0].hash, lammps.jobs[0].hash);
  EXPECT_NE(lammps.jobs[0].params.find(R"("engine":"lammps")"), std::string::npos);
  const auto sweep = planStudyText(
      R"({"base":{"n":100,"box":[6,6]},"sweep":{"engine":["granular","lammps"]}})", config);
  ASSERT_EQ(sweep.jobs.size(), 2u);
  EXPECT_NE(sweep.jobs[0].hash, sweep.jobs[1].hash);
}

TEST(StudyPlanner, SpeedAccuracyExpandsTheSeriesAndTheReference) {
  PlannerConfig config{"v1", 1, {}, GRANULAR_TEST_WORKER, {}};
  const auto plan = planStudyText(
      R"({"name":"sa","kind":"speed-accuracy","base":{"scene":"periodic-flat","n":100,"box":[6,6]},
          "speed_accuracy":{"steps_per_collision":[1.5,10,50],"kn_factors":[0.01,0.25],
                            "reference_steps_per_collision":100}})",
      config);
  ASSERT_EQ(plan.jobs.size(), 8u);  // 7 settings and the probe job
  // t_col of the defaults (Hooke, k_n = 2e5, gamma_n = 50) is 4.97e-3 tau
  const auto sweepOf = [&](std::size_t k) {
    return boost::json::parse(plan.jobs[k].sweep).as_object();
  };
  const auto paramsOf = [&](std::size_t k) {
    return boost::json::parse(plan.jobs[k].params).as_object();
  };
  EXPECT_EQ(sweepOf(0).at("series"), "reference");
  EXPECT_NEAR(paramsOf(0).at("dt").to_number<double>(), 4.97e-3 / 100, 0.01 * 4.97e-5);
  EXPECT_EQ(sweepOf(1).at("series"), "dt");
  EXPECT_EQ(sweepOf(1).at("steps_per_collision").to_number<double>(), 50.0);
  // the refused one is planned; the engine refuses it when it runs
  EXPECT_NEAR(paramsOf(3).at("dt").to_number<double>(), 4.97e-3 / 1.5, 0.01 * 3.3e-3);
  // settle windows span the same time as at the base dt (1e-4): 1000 steps -> 1000 * 1e-4 / dt
  EXPECT_NEAR(paramsOf(0).at("settle").as_object().at("hold_steps").to_number<double>(),
              1000 * 1e-4 / paramsOf(0).at("dt").to_number<double>(), 1.0);
  // the chaos floor: the setting nearest the base dt (t_col/50), the next seed
  EXPECT_EQ(sweepOf(4).at("series"), "seed");
  EXPECT_EQ(sweepOf(4).at("steps_per_collision").to_number<double>(), 50.0);
  EXPECT_EQ(paramsOf(4).at("seed").to_number<double>(), 2.0);
  // k_n softened 4x: gamma_n halves (the same restitution), dt doubles (the same steps per
  // collision)
  EXPECT_EQ(sweepOf(5).at("series"), "kn");
  EXPECT_DOUBLE_EQ(paramsOf(5).at("kn").to_number<double>(), 5e4);
  EXPECT_DOUBLE_EQ(paramsOf(5).at("gamma_n").to_number<double>(), 25.0);
  EXPECT_NEAR(paramsOf(5).at("dt").to_number<double>(), 2e-4, 2e-6);
  EXPECT_DOUBLE_EQ(paramsOf(6).at("kn").to_number<double>(), 2e3);
  // last, the probe job: every setting's stored params, for `granular-worker probe`
  EXPECT_EQ(sweepOf(7).at("series"), "probe");
  const auto probe = paramsOf(7);
  EXPECT_EQ(probe.at("probe"), "speed-accuracy");
  EXPECT_FALSE(probe.contains("stability_kn"));  // the spec gives none: the default k_n
  const auto& settings = probe.at("jobs").as_array();
  ASSERT_EQ(settings.size(), 7u);
  for (std::size_t k = 0; k < settings.size(); ++k) {
    EXPECT_EQ(settings[k].at("id").as_string(), plan.jobs[k].id);
    EXPECT_EQ(settings[k].at("params").as_string(), plan.jobs[k].params);
  }
  EXPECT_EQ(plan.jobs[7].analysis, "{}");
}

TEST(StudyPlanner, SpeedAccuracyErrorsNameTheField) {
  PlannerConfig config{"v1", 1, {}, GRANULAR_TEST_WORKER, {}};
  auto fieldOf = [&](const std::string& extra) {
    try {
      planStudyText(R"({"base":{"n":100,"box":[6,6]},)" + extra + "}", config);
    } catch (const schema::ConfigError& e) {
      return e.field();
    }
    return std::string("<none>");
  };
  EXPECT_EQ(fieldOf(R"("kind":"fast")"), "kind");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","sweep":{"mu":[0,1]})"), "sweep");
  EXPECT_EQ(fieldOf(R"("speed_accuracy":{})"), "speed_accuracy");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"kn_factors":[1.5]})"),
            "speed_accuracy.kn_factors");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"steps_per_collision":[0.1]})"),
            "speed_accuracy.steps_per_collision");
  EXPECT_EQ(
      fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"reference_steps_per_collision":100})"),
      "speed_accuracy.reference_steps_per_collision");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"step":[1]})"),
            "speed_accuracy.step");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"steps_per_collision":[10,10]})"),
            "speed_accuracy.steps_per_collision");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy","speed_accuracy":{"seed_run":1})"),
            "speed_accuracy.seed_run");
  EXPECT_EQ(fieldOf(R"("kind":"speed-accuracy")"), "<none>");
  EXPECT_EQ(fieldOf(R"("kind":"sweep")"), "<none>");
}

TEST(SpeedAccuracy, KolmogorovSmirnovAndParetoFront) {
  // identical densities: 0; disjoint ones: 1; a shifted half: 0.5
  EXPECT_DOUBLE_EQ(ksDistance({0.5, 1.5}, {1, 1}, {0.5, 1.5}, {1, 1}), 0.0);
  EXPECT_DOUBLE_EQ(ksDistance({0.5}, {1}, {1.5}, {1}), 1.0);
  EXPECT_DOUBLE_EQ(ksDistance({0.5, 1.5}, {1, 1}, {1.5, 2.5}, {1, 1}), 0.5);
  std::vector<schema::SpeedAccuracyRun> runs(4);
  runs[0].series = "reference";
  runs[0].wallSeconds = 100;
  runs[0].errors["phi_bulk"] = 0.0;
  const double wall[] = {10, 20, 30}, error[] = {0.1, 0.2, 0.01};
  for (int k = 0; k < 3; ++k) {
    runs[k + 1].series = "dt";
    runs[k + 1].wallSeconds = wall[k];
    runs[k + 1].errors["phi_bulk"] = error[k];
  }
  markParetoFront(runs);
  EXPECT_FALSE(runs[0].pareto.contains("phi_bulk"));  // the reference is not a candidate
  EXPECT_TRUE(runs[1].pareto.at("phi_bulk"));
  EXPECT_FALSE(runs[2].pareto.at("phi_bulk"));  // slower and less accurate than runs[1]
  EXPECT_TRUE(runs[3].pareto.at("phi_bulk"));
}

/// The API over a store in `dir`, with a job manager that is not started (jobs stay queued)
/// and the real worker for the planner's engine checks.
TEST(Api, HandlersWithoutSockets) {
  const fs::path dir = fs::temp_directory_path() / ("granular-api-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    ApiRig rig(dir);
    Api& api = rig.api;
    std::string route;

    HttpRequest post;
    post.method = "POST";
    post.path = "/v1/studies";
    post.body = R"({"base":{"n":100,"box":[6,6]},"sweep":{"seed":[1,2]}})";
    const auto created = api.handle(post, route);
    ASSERT_EQ(created.status, 202) << created.body;
    const auto body = json::parse(created.body);
    EXPECT_EQ(body.at("new_jobs").as_int64(), 2);
    const std::string jobId(body.at("jobs").as_array()[0].at("id").as_string());
    EXPECT_EQ(api.handle(post, route).status, 200);

    const auto job = api.handle(get("/v1/jobs/" + jobId), route);
    EXPECT_EQ(job.status, 200);
    EXPECT_EQ(json::parse(job.body).at("state").as_string(), "queued");
    EXPECT_EQ(api.handle(get("/v1/jobs/" + jobId + "/results"), route).status, 409);

    HttpRequest cancel;
    cancel.method = "POST";
    cancel.path = "/v1/jobs/" + jobId + "/cancel";
    EXPECT_EQ(api.handle(cancel, route).status, 202);
    EXPECT_EQ(api.handle(cancel, route).status, 409);

    post.body = R"({"base":{"mu":-1}})";
    const auto bad = api.handle(post, route);
    EXPECT_EQ(bad.status, 400);
    EXPECT_EQ(errorField(bad), "base.mu");
    for (const char* dt : {"1e-7", "1e-300"}) {  // the engine's floor, 1/1000 of a collision
      post.body = std::string(R"({"base":{"n":100,"box":[6,6],"dt":)") + dt + "}}";
      const auto tiny = api.handle(post, route);
      EXPECT_EQ(tiny.status, 400) << tiny.body;
      EXPECT_EQ(errorField(tiny), "base.dt");
      EXPECT_NE(tiny.body.find("choose dt >= "), std::string::npos) << tiny.body;
    }
    // the fit method by name only
    for (const char* method : {R"("least_squares")", "1", "null"}) {
      post.body =
          std::string(R"({"base":{"n":100,"box":[6,6]},"analysis":{"fit_method":)") + method + "}}";
      const auto badMethod = api.handle(post, route);
      EXPECT_EQ(badMethod.status, 400) << method;
      EXPECT_EQ(errorField(badMethod), "analysis.fit_method") << method;
    }

    auto query = get("/v1/query");
    query.query["sql"] = "DELETE FROM jobs";
    EXPECT_EQ(api.handle(query, route).status, 403);
    auto listing = get("/v1/jobs");
    listing.query["state"] = "nope";
    EXPECT_EQ(errorField(api.handle(listing, route)), "state");
    const auto metricsText = api.handle(get("/metrics"), route).body;
    EXPECT_NE(metricsText.find("granular_queue_depth 1"), std::string::npos) << metricsText;
  }
  {
    schema::Store store((dir / "db2.sqlite").string());
    Metrics metrics;
    LocalExecutor executor;
    JobManager jobs(store, executor, metrics, {});
    ApiConfig config;
    config.token = "secret";
    Api api(store, jobs, metrics, config);
    std::string route;
    auto health = get("/healthz");  // the liveness probe is open
    EXPECT_EQ(api.handle(health, route).status, 200);
    auto request = get("/v1/jobs");
    EXPECT_EQ(api.handle(request, route).status, 401);
    request.authorization = "Bearer secret";
    EXPECT_EQ(api.handle(request, route).status, 200);
  }
  fs::remove_all(dir);
}

TEST(StudyCache, KeyedOnTheFingerprintAndBounded) {
  StudyCache cache(2);
  HttpResponse a;
  a.body = "a";
  cache.put("s", "results", "f1", a);
  ASSERT_TRUE(cache.find("s", "results", "f1"));
  EXPECT_EQ(cache.find("s", "results", "f1")->body, "a");
  EXPECT_FALSE(cache.find("s", "results", "f2"));  // the study's jobs changed
  cache.put("s", "plot x", "f1", a);
  cache.find("s", "results", "f1");  // now the most recently used
  cache.put("s", "plot y", "f1", a);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_TRUE(cache.find("s", "results", "f1"));
  EXPECT_FALSE(cache.find("s", "plot x", "f1"));  // the least recently used went
  HttpResponse streamed;
  streamed.stream = [](std::string&) { return false; };
  cache.put("s", "streamed", "f1", streamed);
  EXPECT_FALSE(cache.find("s", "streamed", "f1"));
  HttpResponse notReady;
  notReady.status = 409;
  cache.put("s", "report", "f1", notReady);
  EXPECT_FALSE(cache.find("s", "report", "f1"));
}

TEST(StudyCache, AStudyIsAggregatedWhenOneOfItsJobsEndsBeforeAnyoneAsks) {
  const fs::path dir =
      fs::temp_directory_path() / ("granular-study-aggregation-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    ApiRig rig(dir);
    const auto [study, job] = submitTwoSeeds(rig.api);
    std::string route;
    const auto other = json::parse(
        rig.api
            .handle(postStudyRequest(R"({"base":{"n":100,"box":[6,6]},"sweep":{"seed":[3]}})"),
                    route)
            .body);
    const std::string otherStudy(other.at("id").as_string());
    // whether study_cache holds the study's aggregate, at whatever fingerprint
    const auto cached = [&](const std::string& id) {
      sqlite3* db = nullptr;
      EXPECT_EQ(sqlite3_open((dir / "db.sqlite").c_str(), &db), SQLITE_OK);
      sqlite3_stmt* s = nullptr;
      EXPECT_EQ(sqlite3_prepare_v2(db,
                                   "SELECT COUNT(*) FROM study_cache c JOIN studies s ON s.key = "
                                   "c.study WHERE s.id = ? AND c.name = 'results'",
                                   -1, &s, nullptr),
                SQLITE_OK);
      sqlite3_bind_text(s, 1, id.c_str(), -1, SQLITE_TRANSIENT);
      EXPECT_EQ(sqlite3_step(s), SQLITE_ROW);
      const int n = sqlite3_column_int(s, 0);
      sqlite3_finalize(s);
      sqlite3_close(db);
      return n > 0;
    };
    const double before =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() -
        1.0;
    EXPECT_EQ(rig.api.aggregateEndedStudies(before), 0u);  // no job has ended yet
    EXPECT_FALSE(cached(study));
    ASSERT_TRUE(rig.store.markCancelled(job));
    EXPECT_EQ(rig.api.aggregateEndedStudies(before), 1u);
    EXPECT_TRUE(cached(study));        // stored without a GET
    EXPECT_FALSE(cached(otherStudy));  // none of its jobs ended
    // the stored aggregate is the one a GET serves, and says the job was cancelled
    const HttpResponse results = rig.api.handle(get("/v1/studies/" + study + "/results"), route);
    ASSERT_EQ(results.status, 200);
    EXPECT_NE(results.body.find("cancelled"), std::string::npos) << results.body;
    const double later =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() +
        60.0;
    EXPECT_EQ(rig.api.aggregateEndedStudies(later), 0u);
  }
  fs::remove_all(dir);
}

TEST(StudyCache, OutlivesTheDaemonInTheStoreUntilTheStudyChangesOrGoes) {
  const fs::path dir =
      fs::temp_directory_path() / ("granular-study-cache-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string study, job;
  {
    ApiRig rig(dir);
    std::string route;
    std::tie(study, job) = submitTwoSeeds(rig.api);
    ASSERT_EQ(rig.api.handle(get("/v1/studies/" + study + "/results"), route).status, 200);
  }
  const auto cachedRows = [&] {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open((dir / "db.sqlite").c_str(), &db), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM study_cache", -1, &s, nullptr),
              SQLITE_OK);
    EXPECT_EQ(sqlite3_step(s), SQLITE_ROW);
    const int n = sqlite3_column_int(s, 0);
    sqlite3_finalize(s);
    sqlite3_close(db);
    return n;
  };
  EXPECT_EQ(cachedRows(), 1);  // the API's GET stored its aggregate
  {
    // a new daemon on the same store: the stored entry, not a recomputation, answers
    schema::Store store((dir / "db.sqlite").string());
    const std::string fingerprint = store.studyFingerprint(study);
    ASSERT_FALSE(fingerprint.empty());
    StudyCache first(4, &store);
    HttpResponse planted;
    planted.body = R"({"planted":true})";
    first.put(study, "results", "build|" + fingerprint, planted);
    StudyCache restarted(4, &store);  // nothing in memory
    const auto hit = restarted.find(study, "results", "build|" + fingerprint);
    ASSERT_TRUE(hit);
    EXPECT_EQ(hit->body, planted.body);
    EXPECT_EQ(hit->contentType, "application/json");
    EXPECT_FALSE(restarted.find(study, "results", "another build|" + fingerprint));
    EXPECT_FALSE(restarted.find(study, "plot fig4", "build|" + fingerprint));
    EXPECT_FALSE(store.putStudyCache("0000000000000000", "results", "x", {"text/plain", "x"}));
    // a job of the study changes state: the fingerprint moves on, and the entry misses
    store.markCancelled(job);
    EXPECT_FALSE(restarted.find(study, "results", "build|" + store.studyFingerprint(study)));
    ASSERT_TRUE(store.deleteStudy(study));
    EXPECT_FALSE(store.findStudyCache(study, "results", "build|" + fingerprint));
  }
  EXPECT_EQ(cachedRows(), 0);  // the rows went with the study
  fs::remove_all(dir);
}

TEST(Api, StudyResultsFollowTheirJobsThroughTheCache) {
  const fs::path dir =
      fs::temp_directory_path() / ("granular-api-cache-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    ApiRig rig(dir);
    std::string route;
    const auto ids = submitTwoSeeds(rig.api);
    const std::string study = ids.first, job = ids.second;
    const auto counts = [&] {
      const auto r = rig.api.handle(get("/v1/studies/" + study + "/results"), route);
      EXPECT_EQ(r.status, 200) << r.body;
      return jsonText(json::parse(r.body).at("groups").as_array()[0].at("counts"));
    };
    const std::string before = counts();
    EXPECT_EQ(counts(), before);  // served again from the cache
    EXPECT_NE(before.find("\"queued\":2"), std::string::npos) << before;
    const std::string fingerprint = rig.store.studyFingerprint(study);
    HttpRequest cancel;
    cancel.method = "POST";
    cancel.path = "/v1/jobs/" + job + "/cancel";
    ASSERT_EQ(rig.api.handle(cancel, route).status, 202);
    EXPECT_NE(rig.store.studyFingerprint(study), fingerprint);
    const std::string after = counts();
    EXPECT_NE(after.find("\"cancelled\":1"), std::string::npos) << after;
    EXPECT_EQ(rig.store.studyFingerprint("0000000000000000"), "");
  }
  fs::remove_all(dir);
}

TEST(SpeedAccuracy, StabilityMapKeepsItsBitsThroughTheStoredSpelling) {
  schema::StabilityMap map;
  map.energyThreshold = 1.1;
  map.periods = 40;
  schema::StabilityLaw law;
  law.law = schema::ContactLaw::Hertz;
  law.kn = 2e5;
  law.dtUnit = 2.0 / std::sqrt(3.0e5);  // digits no short decimal spells
  schema::StabilityPoint p;
  p.dtFraction = 0.1 + 0.2;
  p.gammaDt = 1.0 / 3.0;
  p.energyGrowth = std::numeric_limits<double>::infinity();
  p.stopped = true;
  p.diagnostic = "overlap 0.06 > 0.05";
  law.points.push_back(p);
  law.boundaries.push_back({});
  map.laws.push_back(law);
  const std::string text =
      json::serialize(schema::stabilityMapToJson(map, schema::NumberSpelling::Exact));
  const schema::StabilityMap back = schema::stabilityMapFromJson(json::parse(text));
  EXPECT_EQ(back.laws.at(0).law, schema::ContactLaw::Hertz);
  EXPECT_EQ(back.laws[0].dtUnit, law.dtUnit);
  EXPECT_EQ(back.laws[0].points.at(0).dtFraction, p.dtFraction);
  EXPECT_EQ(back.laws[0].points[0].gammaDt, p.gammaDt);
  EXPECT_TRUE(std::isinf(back.laws[0].points[0].energyGrowth));
  EXPECT_TRUE(std::isnan(back.laws[0].points[0].restitution));
  EXPECT_EQ(back.laws[0].points[0].diagnostic, p.diagnostic);
  // served: the same JSON whichever spelling it was read from
  EXPECT_EQ(json::serialize(schema::stabilityMapToJson(back)),
            json::serialize(schema::stabilityMapToJson(map)));
  EXPECT_THROW(schema::stabilityMapFromJson(json::parse(R"({"energy_threshold":"x"})")),
               std::invalid_argument);
}

TEST(Api, SpeedAccuracyIsServedFromTheProbeJobsStoredResult) {
  const fs::path dir =
      fs::temp_directory_path() / ("granular-api-sa-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "probe" / "plots");
  {
    ApiRig rig(dir);
    schema::Store& store = rig.store;
    Api& api = rig.api;
    std::string route;
    HttpRequest post;
    post.method = "POST";
    post.path = "/v1/studies";
    post.body =
        R"({"name":"sa","kind":"speed-accuracy","base":{"scene":"periodic-flat","n":100,"box":[6,6]},
                    "speed_accuracy":{"steps_per_collision":[10,50],"kn_factors":[0.25],
                                      "reference_steps_per_collision":100,"seed_run":false}})";
    const auto created = api.handle(post, route);
    ASSERT_EQ(created.status, 202) << created.body;
    const std::string study(json::parse(created.body).at("id").as_string());
    std::string probe, reference;
    for (const auto& m : store.studyMembers(study)) {
      const auto series = json::parse(m.sweep).at("series").as_string();
      if (series == kProbeSeries) probe = m.jobId;
      if (series == "reference") reference = m.jobId;
    }
    ASSERT_FALSE(probe.empty());
    const std::string base = "/v1/studies/" + study;
    // before the probe has run: no map, no pictures, no restitution
    auto results = json::parse(api.handle(get(base + "/results"), route).body);
    EXPECT_TRUE(results.at("stability").is_null());
    EXPECT_EQ(results.at("speed_accuracy").at("runs").as_array().size(),
              4u);  // the probe is no run
    EXPECT_TRUE(results.at("speed_accuracy")
                    .at("runs")
                    .as_array()[0]
                    .at("values")
                    .at("restitution")
                    .is_null());
    EXPECT_EQ(api.handle(get(base + "/plots/stability.svg"), route).status, 409);
    EXPECT_EQ(api.handle(get(base + "/plots/speed-accuracy.svg"), route).status, 409);

    // the probe job's directory as `granular-worker probe` writes it, ingested as any job's
    schema::StabilityMap map;
    map.periods = 40;
    map.laws.push_back({});
    map.laws[0].kn = 2e5;
    map.laws[0].dtUnit = 2.0 / std::sqrt(4e5);
    const double e = 1.0 / 1.1;  // no short decimal spells it
    json::object restitution{
        {"speed", "1"},
        {"jobs",
         json::object{{reference, json::object{{"restitution", schema::exactNumber(e)},
                                               {"phases", json::array{schema::exactNumber(e)}}}}}}};
    json::object result{
        {"state", "succeeded"},
        {"params", json::object{}},
        {"packing", json::object{}},
        {"run", json::object{{"probe", "speed-accuracy"}}},
        {"statistics", json::object{{"restitution", restitution},
                                    {"stability_map", schema::stabilityMapToJson(
                                                          map, schema::NumberSpelling::Exact)}}}};
    std::ofstream(dir / "probe" / "result.json") << json::serialize(result);
    std::ofstream(dir / "probe" / "plots" / "stability.svg") << "<svg>the probe's map</svg>";
    ASSERT_TRUE(store.markRunning(probe, "local", std::nullopt));
    ASSERT_TRUE(ingestJobDirectory(store, probe, dir / "probe").ok);

    const std::string text = api.handle(get(base + "/results"), route).body;
    results = json::parse(text);
    EXPECT_EQ(jsonText(results.at("stability")), jsonText(schema::stabilityMapToJson(map)));
    const auto& ref = results.at("speed_accuracy").at("runs").as_array()[0];
    EXPECT_EQ(ref.at("series").as_string(), "reference");
    // the probe's bits, served in shortest round-trip form (compared as text: Boost.JSON's
    // parser may round the last bit)
    EXPECT_NE(text.find("\"restitution\":" + schema::formatNumber(e) + "}"), std::string::npos)
        << text;
    for (const auto& g : results.at("groups").as_array()) {
      EXPECT_NE(g.at("params").at("series").as_string(), kProbeSeries);
    }
    const auto picture = api.handle(get(base + "/plots/stability.svg"), route);
    EXPECT_EQ(picture.status, 200);
    EXPECT_EQ(picture.contentType, "image/svg+xml");
    EXPECT_EQ(picture.body, "<svg>the probe's map</svg>");
  }
  fs::remove_all(dir);
}

TEST(Slurm, ParsesSqueueJsonOfSeveralSlurmVersions) {
  // 22.05 (openapi v0.0.38): state a string, exit code a number
  const auto old = parseSqueueJson(
      R"({"meta":{},"errors":[],"jobs":[{"job_id":7,"name":"granular-ab","comment":"granular:t:ab",)"
      R"("job_state":"RUNNING","exit_code":0},{"job_id":8,"name":"x","job_state":"CANCELLED",)"
      R"("exit_code":15}]})");
  ASSERT_EQ(old.size(), 2u);
  EXPECT_EQ(old[0].jobId, 7);
  EXPECT_EQ(old[0].comment, "granular:t:ab");
  EXPECT_EQ(old[0].state, "RUNNING");
  EXPECT_EQ(old[1].state, "CANCELLED");
  EXPECT_EQ(*old[1].exitCode, 15);
  EXPECT_TRUE(old[1].comment.empty());
  // 23.11+: state a list, numbers as {"set","number"}, exit code an object
  const auto recent = parseSqueueJson(
      R"({"jobs":[{"job_id":{"set":true,"infinite":false,"number":9},"name":"n","comment":"c",)"
      R"("job_state":["COMPLETED"],"exit_code":{"status":["SUCCESS"],)"
      R"("return_code":{"set":true,"infinite":false,"number":0}}}]})");
  ASSERT_EQ(recent.size(), 1u);
  EXPECT_EQ(recent[0].jobId, 9);
  EXPECT_EQ(recent[0].state, "COMPLETED");
  EXPECT_EQ(*recent[0].exitCode, 0);
  EXPECT_THROW(parseSqueueJson("squeue: error: ..."), std::runtime_error);
  EXPECT_THROW(parseSqueueJson("{}"), std::runtime_error);
  EXPECT_TRUE(isTerminalSlurmState("TIMEOUT"));
  EXPECT_FALSE(isTerminalSlurmState("PENDING"));
  EXPECT_FALSE(isTerminalSlurmState("COMPLETING"));
}

TEST(Slurm, ValidatesTimeLimitsAndPartitions) {
  for (const char* ok : {"30", "30:00", "2:00:00", "1-12", "1-12:30", "1-12:30:00", "infinite"}) {
    EXPECT_TRUE(isValidSlurmTimeLimit(ok)) << ok;
  }
  for (const char* bad : {"", "abc", "1:2:3:4", "-5", "1h", "30 ; rm -rf"}) {
    EXPECT_FALSE(isValidSlurmTimeLimit(bad)) << bad;
  }
  EXPECT_TRUE(isValidSlurmPartition("debug"));
  EXPECT_TRUE(isValidSlurmPartition("gpu-a100,cpu.long"));
  EXPECT_FALSE(isValidSlurmPartition(""));
  EXPECT_FALSE(isValidSlurmPartition("a b"));
  EXPECT_FALSE(isValidSlurmPartition("x;y"));
}

TEST(Slurm, BatchScriptQuotesTheCommandLine) {
  LaunchSpec spec;
  spec.jobId = "abc";
  spec.jobDirectory = "/shared/jobs/abc";
  spec.program = "/opt/granular/bin/granular-worker";
  spec.arguments = {"run", "/shared/jobs/abc/spec.json", "--out", "it's here"};
  spec.lockFile = "/shared/jobs/abc/lock";
  spec.environment = {"OMP_PROC_BIND=close"};
  const std::string script = slurmBatchScript(spec);
  EXPECT_NE(script.find("flock -n -E 75 '/shared/jobs/abc/lock' "
                        "'/opt/granular/bin/granular-worker' 'run' '/shared/jobs/abc/spec.json' "
                        "'--out' 'it'\\''s here'\n"),
            std::string::npos)
      << script;
  EXPECT_NE(script.find("export OMP_PROC_BIND='close'"), std::string::npos);
  EXPECT_NE(script.find("mv -f '/shared/jobs/abc/exit_code.tmp' '/shared/jobs/abc/exit_code'"),
            std::string::npos);
}

TEST(StudyPlanner, ExecutorBlockIsValidatedAndKeptOutOfTheJobIdentity) {
  PlannerConfig config;
  config.worker = GRANULAR_TEST_WORKER;
  config.engineVersion = "test";
  config.executors = {"local", "slurm"};
  const auto plain = planStudy(json::parse(R"({"base":{"n":100,"box":[6,6]}})"), config);
  const auto slurm =
      planStudy(json::parse(R"({"base":{"n":100,"box":[6,6]},"executor":{"kind":"slurm",)"
                            R"("partition":"debug","time_limit":30,"cpus_per_job":2}})"),
                config);
  ASSERT_EQ(slurm.jobs.size(), 1u);
  EXPECT_EQ(slurm.jobs[0].id, plain.jobs[0].id);
  EXPECT_TRUE(plain.jobs[0].executorRequest.empty());
  EXPECT_EQ(slurm.jobs[0].executorRequest,
            R"({"cpus_per_job":2,"kind":"slurm","partition":"debug","time_limit":"30"})");
  EXPECT_EQ(planStudy(json::parse(R"({"base":{"n":100,"box":[6,6]},"executor":"slurm"})"), config)
                .jobs[0]
                .executorRequest,
            R"({"kind":"slurm"})");

  auto fieldOf = [&](const char* text, const PlannerConfig& c) -> std::string {
    try {
      planStudy(json::parse(text), c);
    } catch (const schema::ConfigError& e) {
      return e.field();
    }
    return "(accepted)";
  };
  EXPECT_EQ(fieldOf(R"({"executor":"cloud"})", config), "executor");
  EXPECT_EQ(fieldOf(R"({"executor":3})", config), "executor");
  EXPECT_EQ(fieldOf(R"({"executor":{}})", config), "executor.kind");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","partition":"a b"}})", config),
            "executor.partition");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","time_limit":"soon"}})", config),
            "executor.time_limit");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","time_limit":0}})", config),
            "executor.time_limit");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","cpus_per_job":0}})", config),
            "executor.cpus_per_job");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","cpus_per_job":1.5}})", config),
            "executor.cpus_per_job");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm","nodes":2}})", config), "executor.nodes");
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"local","partition":"debug"}})", config),
            "executor.partition");
  PlannerConfig localOnly;
  localOnly.worker = GRANULAR_TEST_WORKER;
  EXPECT_EQ(fieldOf(R"({"executor":{"kind":"slurm"}})", localOnly), "executor.kind");
  EXPECT_EQ(fieldOf(R"({"executor":"local"})", localOnly), "(accepted)");
}

namespace {

std::string goldenFile(const std::string& job, const std::string& name) {
  std::ifstream in(fs::path(GRANULAR_SOURCE_DIR) / "tests/regression/golden" / job / name,
                   std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST(JobResult, ResultJsonOfTheGoldenPackingsRoundTripsByteForByte) {
  for (const char* job : {"cylinder", "flat-hertz-frictionless", "rough-hooke"}) {
    // the golden copies mask the wall-clock and memory numbers; any number stands in for them
    std::string text = goldenFile(job, "result.json");
    ASSERT_FALSE(text.empty()) << job;
    for (const auto& [key, number] : {std::pair<std::string, std::string>{"\"wall_s\":", "1.25E3"},
                                      {"\"particle_steps_per_s\":", "1.25E3"},
                                      {"\"peak_memory_bytes\":", "7585792"},
                                      {"\"bytes_per_particle\":", "3.792896E3"}}) {
      const auto at = text.find(key + "null");
      ASSERT_NE(at, std::string::npos) << job << " " << key;
      text.replace(at + key.size(), 4, number);
    }
    const json::value parsed = json::parse(text);
    const schema::JobResult result = schema::jobResultFromJson(parsed);
    EXPECT_TRUE(result.succeeded);
    // what the store received before the typed result: the parsed blocks serialized again
    // (Boost.JSON's default parser may move a double by one ulp, the typed read does the same)
    const std::string stored = json::serialize(parsed);
    const std::string typed = schema::jobResultText(result);
    EXPECT_TRUE(typed == stored)
        << job << ": differs from byte "
        << std::mismatch(typed.begin(), typed.end(), stored.begin(), stored.end()).first -
               typed.begin();
  }
}

TEST(JobResult, FailedResultKeepsItsErrorAndReadsAnUnknownStateAsFailed) {
  schema::JobResult failed;
  failed.params = schema::jobSpecFromJson(json::parse(R"({"n":100,"box":[6,6]})"));
  failed.error = {"simulation_error", "overlap 0.06 > 0.05", 1200, 17};
  const std::string text = schema::jobResultText(failed);
  EXPECT_NE(
      text.find(
          R"("error":{"code":"simulation_error","message":"overlap 0.06 > 0.05","step":1200,"particle":17})"),
      std::string::npos)
      << text;
  const schema::JobResult back = schema::jobResultFromJson(json::parse(text));
  EXPECT_FALSE(back.succeeded);
  EXPECT_EQ(back.error.step, 1200);
  EXPECT_EQ(schema::jobResultText(back), text);
  const schema::JobResult odd = schema::jobResultFromJson(json::parse(R"({"state":"weird"})"));
  EXPECT_FALSE(odd.succeeded);
  EXPECT_EQ(odd.error.code, "run_failed");
}

TEST(PackingTables, GoldenTablesReadBackAndWriteTheSameBytes) {
  const std::string particles = goldenFile("cylinder", "particles.csv");
  const std::string contacts = goldenFile("cylinder", "contacts.csv");
  ASSERT_FALSE(particles.empty());
  ASSERT_FALSE(contacts.empty());
  std::string out = schema::particleCsvHeader();
  std::istringstream pin(particles);
  schema::readParticlesCsv(pin, "particles.csv",
                           [&](const schema::Particle& p) { schema::appendParticleCsv(out, p); });
  EXPECT_EQ(out, particles);
  out = schema::contactCsvHeader();
  std::size_t walls = 0;
  std::istringstream cin(contacts);
  schema::readContactsCsv(cin, "contacts.csv", [&](const schema::Contact& c) {
    walls += c.kind == schema::ContactKind::ParticleWall;
    schema::appendContactCsv(out, c);
  });
  EXPECT_EQ(out, contacts);
  EXPECT_GT(walls, 0u);
  std::istringstream bad("id,x\n1,2\n");
  EXPECT_THROW(schema::readParticlesCsv(bad, "particles.csv", [](const schema::Particle&) {}),
               std::runtime_error);
}

TEST(JobSpec, ValidateIsTheOneRangeCheck) {
  auto fieldOf = [](const std::string& text) {
    try {
      schema::jobSpecFromJson(json::parse(text));
    } catch (const schema::ConfigError& e) {
      return e.field() + ": " + e.what();
    }
    return std::string("accepted");
  };
  // once the engine's check, now the spec's own
  EXPECT_EQ(fieldOf(R"({"mu":0.5,"kt":0,"n":100,"box":[6,6]})"), "kt: kt must be > 0 when mu > 0");
  EXPECT_EQ(fieldOf(R"({"mu":0,"kt":0,"n":100,"box":[6,6]})"), "accepted");
  EXPECT_EQ(fieldOf(R"({"mu":10.5,"n":100,"box":[6,6]})"), "mu: mu = 10.5 must be in [0, 10]");
  EXPECT_EQ(fieldOf(R"({"threads":0,"n":100,"box":[6,6]})"),
            "threads: threads = 0 must be in [1, 256]");
  EXPECT_EQ(fieldOf(R"({"threads":300,"n":100,"box":[6,6]})"),
            "threads: threads = 300 must be in [1, 256]");
}
