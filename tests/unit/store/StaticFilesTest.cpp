// The dashboard's static files and the worker-log route of granulard, without sockets: safe
// names only, no escape through a symlink, Content-Type by extension, the token not needed for
// the files but for the API, and the log's last MiB or a JSON 404.
#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <filesystem>
#include <fstream>

#include "executors/Executor.hpp"
#include "http/Api.hpp"
#include "http/StaticFiles.hpp"
#include "jobs/JobManager.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

void write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

HttpRequest get(const std::string& path, const std::string& authorization = "") {
  HttpRequest r;
  r.method = "GET";
  r.path = path;
  r.authorization = authorization;
  return r;
}

std::string header(const HttpResponse& r, const std::string& name) {
  for (const auto& [k, v] : r.headers) {
    if (k == name) return v;
  }
  return {};
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("granular-static-" + std::to_string(::getpid()));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

}  // namespace

TEST(StaticFiles, ContentTypesAndNames) {
  EXPECT_EQ(staticContentType("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(staticContentType("app.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(staticContentType("STYLE.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(staticContentType("plot.svg"), "image/svg+xml");
  EXPECT_EQ(staticContentType("Makefile"), "");
  EXPECT_EQ(staticContentType("a.cmake"), "");
  EXPECT_TRUE(isSafeStaticName("three.module.min.js"));
  EXPECT_FALSE(isSafeStaticName(""));
  EXPECT_FALSE(isSafeStaticName(".."));
  EXPECT_FALSE(isSafeStaticName(".hidden.js"));
  EXPECT_FALSE(isSafeStaticName("a/b.js"));
  EXPECT_FALSE(isSafeStaticName("a\\b.js"));
  EXPECT_FALSE(isSafeStaticName(std::string(200, 'a') + ".js"));
}

TEST(StaticFiles, ServesRegularFilesInsideTheRootOnly) {
  TempDir tmp;
  const fs::path root = tmp.path / "web";
  write(root / "index.html", "<!doctype html><p>hi</p>");
  write(root / "app.js", "export {};");
  write(tmp.path / "secret.js", "the daemon's secrets");
  fs::create_directories(root / "sub.js");
  fs::create_symlink(tmp.path / "secret.js", root / "escape.js");
  fs::create_symlink(root / "app.js", root / "alias.js");

  const auto page = serveStaticFile(root, "index.html");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.body, "<!doctype html><p>hi</p>");
  EXPECT_EQ(page.contentType, "text/html; charset=utf-8");
  EXPECT_NE(header(page, "Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  EXPECT_EQ(header(page, "X-Content-Type-Options"), "nosniff");
  const auto script = serveStaticFile(root, "app.js");
  EXPECT_EQ(script.status, 200);
  EXPECT_EQ(script.contentType, "text/javascript; charset=utf-8");
  EXPECT_EQ(serveStaticFile(root, "alias.js").body, "export {};");  // a link inside the root

  EXPECT_EQ(serveStaticFile(root, "escape.js").status, 404);  // a link out of the root
  EXPECT_EQ(serveStaticFile(root, "sub.js").status, 404);     // a directory: no listing
  EXPECT_EQ(serveStaticFile(root, "../secret.js").status, 404);
  EXPECT_EQ(serveStaticFile(root, "missing.js").status, 404);
  EXPECT_EQ(serveStaticFile(fs::path(), "index.html").status, 404);
  const auto missing = serveStaticFile(root, "missing.js");
  EXPECT_EQ(json::parse(missing.body).at("error").at("code").as_string(), "not_found");
}

TEST(StaticFiles, WorkerLogIsItsLastMebibyteOrA404) {
  TempDir tmp;
  const fs::path jobs = tmp.path / "jobs";
  EXPECT_EQ(serveWorkerLog({jobs}, "abc").status, 404);
  write(jobs / "abc" / "worker.log", "warning: something\n");
  const auto log = serveWorkerLog({tmp.path / "elsewhere", jobs}, "abc");
  EXPECT_EQ(log.status, 200);
  EXPECT_EQ(log.body, "warning: something\n");
  EXPECT_EQ(log.contentType, "text/plain; charset=utf-8");
  EXPECT_EQ(header(log, "X-Log-Truncated"), "");
  write(jobs / "big" / "worker.log", std::string(kMaxLogBytes, 'x') + "tail\n");
  const auto big = serveWorkerLog({jobs}, "big");
  EXPECT_EQ(big.body.size(), kMaxLogBytes);
  EXPECT_TRUE(big.body.ends_with("xtail\n"));
  EXPECT_EQ(header(big, "X-Log-Truncated"), "true");
  write(tmp.path / "private.txt", "not a log");
  fs::create_directories(jobs / "linked");
  fs::create_symlink(tmp.path / "private.txt", jobs / "linked" / "worker.log");
  EXPECT_EQ(serveWorkerLog({jobs}, "linked").status, 404);
}

TEST(StaticFiles, ApiServesTheFilesWithoutTheTokenAndTheDataWithIt) {
  TempDir tmp;
  write(tmp.path / "web" / "index.html", "<!doctype html>");
  write(tmp.path / "web" / "app.js", "export {};");
  schema::Store store((tmp.path / "db.sqlite").string());
  Metrics metrics;
  LocalExecutor executor;
  JobManagerConfig jobConfig;
  jobConfig.dataDir = tmp.path;
  jobConfig.worker = "/nonexistent";
  JobManager jobs(store, executor, metrics, jobConfig);  // not started: jobs stay queued
  ApiConfig config;
  config.token = "secret";
  config.planner.engineVersion = "test";
  config.planner.worker = GRANULAR_TEST_WORKER;  // the engine's checks of a submitted study
  config.webRoot = tmp.path / "web";
  config.jobRoots = {tmp.path / "jobs"};
  Api api(store, jobs, metrics, config);
  std::string route;

  EXPECT_EQ(api.handle(get("/"), route).body, "<!doctype html>");
  EXPECT_EQ(api.handle(get("/web/app.js"), route).status, 200);
  EXPECT_EQ(api.handle(get("/web/nope.js"), route).status, 404);
  EXPECT_EQ(api.handle(get("/web/a/app.js"), route).status, 401);  // not a dashboard path
  EXPECT_EQ(api.handle(get("/v1/studies"), route).status, 401);
  HttpRequest post = get("/", "Bearer secret");
  post.method = "POST";
  EXPECT_EQ(api.handle(post, route).status, 405);

  post.path = "/v1/studies";
  post.body = R"({"base":{"n":100,"box":[6,6]}})";
  const auto created = api.handle(post, route);
  ASSERT_EQ(created.status, 202) << created.body;
  const std::string id(json::parse(created.body).at("jobs").as_array()[0].at("id").as_string());
  EXPECT_EQ(api.handle(get("/v1/jobs/" + id + "/log"), route).status, 401);
  const auto none = api.handle(get("/v1/jobs/" + id + "/log", "Bearer secret"), route);
  EXPECT_EQ(none.status, 404);
  EXPECT_NE(none.body.find("no worker log"), std::string::npos);
  EXPECT_EQ(route, "/v1/jobs/{id}/log");
  write(tmp.path / "jobs" / id / "worker.log", "granular-worker: note\n");
  const auto log = api.handle(get("/v1/jobs/" + id + "/log", "Bearer secret"), route);
  EXPECT_EQ(log.status, 200);
  EXPECT_EQ(log.body, "granular-worker: note\n");
  const auto unknown = api.handle(get("/v1/jobs/0000000000000000/log", "Bearer secret"), route);
  EXPECT_EQ(unknown.status, 404);
  EXPECT_EQ(json::parse(unknown.body).at("error").at("code").as_string(), "not_found");
}
