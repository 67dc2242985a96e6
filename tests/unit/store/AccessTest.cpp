/// Who may use the API and how much, without sockets: the token on every route, the Host and
/// Origin checks, the quotas of a submission, and the daemon's token file.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <filesystem>
#include <fstream>

#include "common/TokenFile.hpp"
#include "executors/Executor.hpp"
#include "http/Access.hpp"
#include "http/Api.hpp"
#include "jobs/JobManager.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

HttpRequest request(const std::string& method, const std::string& path) {
  HttpRequest r;
  r.method = method;
  r.path = path;
  return r;
}

std::string errorCode(const HttpResponse& r) {
  return std::string(json::parse(r.body).at("error").at("code").as_string());
}

/// A fresh directory under the temporary directory, removed at the end of the test.
struct TempDir {
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / (name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path path;
};

/// The API over a store in `dir` with the given access settings; its job manager is not
/// started, so that submitted jobs stay queued.
struct AccessRig {
  AccessRig(const fs::path& dir, const std::string& token, QuotaLimits quota)
      : store((dir / "db.sqlite").string()),
        jobs(store, executor, metrics, jobConfig(dir)),
        api(store, jobs, metrics, apiConfig(token, quota)) {
    api.setListenAddress("127.0.0.1", 8470);
  }
  static JobManagerConfig jobConfig(const fs::path& dir) {
    JobManagerConfig c;
    c.dataDir = dir;
    c.worker = "/nonexistent";
    return c;
  }
  static ApiConfig apiConfig(const std::string& token, QuotaLimits quota) {
    ApiConfig c;
    c.token = token;
    c.access.quota = quota;
    c.planner.engineVersion = "test";
    c.planner.worker = GRANULAR_TEST_WORKER;
    return c;
  }
  HttpResponse submit(const std::string& body) {
    HttpRequest post = request("POST", "/v1/studies");
    post.body = body;
    post.authorization = "Bearer secret";
    std::string route;
    return api.handle(post, route);
  }
  schema::Store store;
  Metrics metrics;
  LocalExecutor executor;
  JobManager jobs;
  Api api;
};

/// A request on every route (path parameters filled in), as the router lists them.
std::vector<HttpRequest> everyRoute(const Api& api) {
  std::vector<HttpRequest> out;
  for (const auto& [method, pattern] : api.routes()) {
    std::string path = pattern;
    for (const auto& [from, to] :
         {std::pair<std::string, std::string>{"{id}", "0123456789abcdef"}, {"{name}", "pfn"}}) {
      for (auto at = path.find(from); at != std::string::npos; at = path.find(from)) {
        path.replace(at, from.size(), to);
      }
    }
    out.push_back(request(method, path));
  }
  return out;
}

}  // namespace

TEST(Access, EveryRouteButHealthzAndTheDashboardNeedsTheToken) {
  TempDir dir("granular-access-routes");
  AccessRig rig(dir.path, "secret", {});
  const auto requests = everyRoute(rig.api);
  ASSERT_GE(requests.size(), 20u);
  int open = 0;
  for (HttpRequest r : requests) {
    std::string route;
    const bool dashboard = r.path == "/" || r.path.rfind("/web/", 0) == 0;
    const auto refused = rig.api.handle(r, route);
    if (r.path == "/healthz" || dashboard) {
      EXPECT_NE(refused.status, 401) << r.method << " " << r.path;
      ++open;
      continue;
    }
    EXPECT_EQ(refused.status, 401) << r.method << " " << r.path;
    EXPECT_EQ(errorCode(refused), "unauthorized") << r.path;
    r.authorization = "bEaReR secret";  // the scheme is case-insensitive
    EXPECT_NE(rig.api.handle(r, route).status, 401) << r.method << " " << r.path;
    r.authorization = "Bearer wrong";
    EXPECT_EQ(rig.api.handle(r, route).status, 401) << r.method << " " << r.path;
  }
  EXPECT_EQ(open, 3);
}

TEST(Access, ForeignOriginsAreRefusedOnEveryRoute) {
  TempDir dir("granular-access-origin");
  AccessRig rig(dir.path, "secret", {});
  for (HttpRequest r : everyRoute(rig.api)) {
    r.authorization = "Bearer secret";
    r.host = "127.0.0.1:8470";
    std::string route;
    for (const char* origin :
         {"http://evil.example", "http://evil.example:8470", "null", "https://127.0.0.1:8470",
          "http://127.0.0.1:8471", "http://localhost:8470"}) {
      r.origin = origin;
      const auto refused = rig.api.handle(r, route);
      EXPECT_EQ(refused.status, 403) << r.method << " " << r.path << " from " << origin;
      EXPECT_EQ(errorCode(refused), "forbidden_origin") << r.path;
    }
    r.origin = "http://127.0.0.1:8470";  // the daemon's own pages
    EXPECT_NE(rig.api.handle(r, route).status, 403) << r.method << " " << r.path;
  }
}

TEST(Access, TheHostMustNameTheDaemon) {
  AccessConfig loopback;
  loopback.listenHost = "127.0.0.1";
  loopback.listenPort = 8470;
  for (const char* host :
       {"127.0.0.1:8470", "localhost:8470", "LocalHost:8470", "[::1]:8470", "127.0.0.2:8470"}) {
    EXPECT_TRUE(acceptableHost(loopback, host)) << host;
  }
  for (const char* host :
       {"evil.example:8470", "evil.example", "127.0.0.1:8471", "localhost", "10.0.0.5:8470", "",
        ":8470", "[::1", "127.0.0.1:x", "127.0.0.1:99999"}) {
    EXPECT_FALSE(acceptableHost(loopback, host)) << host;
  }
  AccessConfig named = loopback;
  named.allowedHosts = {"granular.lab", "proxy.lab:443"};
  EXPECT_TRUE(acceptableHost(named, "granular.lab:8470"));
  EXPECT_TRUE(acceptableHost(named, "GRANULAR.LAB:1234"));  // a name without a port: any port
  EXPECT_TRUE(acceptableHost(named, "proxy.lab:443"));
  EXPECT_FALSE(acceptableHost(named, "proxy.lab:8470"));
  EXPECT_FALSE(acceptableHost(named, "other.lab:8470"));
  AccessConfig wildcard = loopback;
  wildcard.listenHost = "0.0.0.0";
  EXPECT_TRUE(acceptableHost(wildcard, "10.0.0.5:8470"));
  EXPECT_TRUE(acceptableHost(wildcard, "[fe80::1]:8470"));
  EXPECT_FALSE(acceptableHost(wildcard, "rebound.evil.example:8470"));
  AccessConfig specific = loopback;
  specific.listenHost = "10.0.0.5";
  EXPECT_TRUE(acceptableHost(specific, "10.0.0.5:8470"));
  EXPECT_TRUE(acceptableHost(specific, "localhost:8470"));
  EXPECT_FALSE(acceptableHost(specific, "10.0.0.6:8470"));
  specific.listenPort = 80;
  EXPECT_TRUE(acceptableHost(specific, "10.0.0.5"));  // no port: 80

  // the origin must be this request's own Host
  EXPECT_TRUE(acceptableOrigin(loopback, "http://localhost:8470", std::string("localhost:8470")));
  EXPECT_FALSE(acceptableOrigin(loopback, "http://localhost:8470", std::string("127.0.0.1:8470")));
  EXPECT_TRUE(acceptableOrigin(loopback, "http://127.0.0.1:8470", std::nullopt));
  EXPECT_FALSE(acceptableOrigin(loopback, "http://127.0.0.1:8470/x", std::nullopt));
  EXPECT_FALSE(acceptableOrigin(wildcard, "http://10.9.9.9:8470", std::string("10.0.0.5:8470")));
  EXPECT_FALSE(acceptableOrigin(loopback, "https://127.0.0.1:8470", std::string("127.0.0.1:8470")));
  // behind a TLS proxy forwarding an allowed name
  EXPECT_TRUE(acceptableOrigin(named, "https://granular.lab", std::string("granular.lab")));
  EXPECT_FALSE(acceptableOrigin(named, "https://granular.lab", std::string("other.lab")));
  EXPECT_FALSE(acceptableOrigin(named, "ftp://granular.lab", std::string("granular.lab")));

  TempDir dir("granular-access-host");
  AccessRig rig(dir.path, "", {});
  HttpRequest r = request("POST", "/v1/jobs/0123456789abcdef/cancel");
  r.host = "rebound.evil.example:8470";
  std::string route;
  const auto refused = rig.api.handle(r, route);
  EXPECT_EQ(refused.status, 403);
  EXPECT_EQ(errorCode(refused), "bad_host");
  r.host = "localhost:8470";
  EXPECT_EQ(rig.api.handle(r, route).status, 404);  // no such job: past the checks
}

TEST(Access, ThreadsAboveTheQuotaAreRefused) {
  TempDir dir("granular-access-threads");
  QuotaLimits quota;
  quota.maxThreadsPerJob = 4;
  AccessRig rig(dir.path, "secret", quota);
  const auto refused =
      rig.submit(R"({"base":{"n":100,"box":[6,6],"threads":2},"sweep":{"threads":[4,8]}})");
  ASSERT_EQ(refused.status, 429) << refused.body;
  const auto error = json::parse(refused.body).at("error");
  EXPECT_EQ(error.at("code").as_string(), "quota_exceeded");
  EXPECT_EQ(error.at("field").as_string(), "threads");
  const std::string message(error.at("message").as_string());
  EXPECT_NE(message.find("--max-threads-per-job 4"), std::string::npos) << message;
  EXPECT_NE(message.find("threads = 8"), std::string::npos) << message;
  EXPECT_EQ(rig.store.jobCounts().at(schema::JobState::Queued), 0);
  HttpRequest dry = request("POST", "/v1/studies");
  dry.query["dry_run"] = "1";
  dry.authorization = "Bearer secret";
  dry.body = R"({"base":{"n":100,"box":[6,6],"threads":8}})";
  std::string route;
  EXPECT_EQ(rig.api.handle(dry, route).status, 429);  // a dry run says what a submission would
  EXPECT_EQ(rig.submit(R"({"base":{"n":100,"box":[6,6],"threads":4}})").status, 202);
}

TEST(Access, QueuedParticleStepsAboveTheQuotaAreRefused) {
  TempDir dir("granular-access-steps");
  // one job: 100 particles x 10 tau / 1e-4 tau = 1e7 particle-steps
  QuotaLimits quota;
  quota.maxQueuedParticleSteps = 2.5e7;
  AccessRig rig(dir.path, "secret", quota);
  const std::string two = R"({"name":"a","base":{"n":100,"box":[6,6],"settle":{"max_time":10}},
                              "sweep":{"seed":[1,2]}})";
  EXPECT_EQ(rig.submit(two).status, 202);
  EXPECT_EQ(rig.submit(two).status, 200);  // the same jobs again: nothing more is queued
  const auto refused =
      rig.submit(R"({"name":"b","base":{"n":100,"box":[6,6],"settle":{"max_time":10}},
                     "sweep":{"seed":[3,4]}})");
  ASSERT_EQ(refused.status, 429) << refused.body;
  EXPECT_EQ(errorCode(refused), "quota_exceeded");
  const std::string message(json::parse(refused.body).at("error").at("message").as_string());
  EXPECT_NE(message.find("2e+07"), std::string::npos) << message;    // queued, and asked
  EXPECT_NE(message.find("4e+07"), std::string::npos) << message;    // the sum
  EXPECT_NE(message.find("2.5e+07"), std::string::npos) << message;  // the limit
  EXPECT_EQ(rig.store.jobCounts().at(schema::JobState::Queued), 2);
  // a cancelled job no longer counts
  const auto jobs = json::parse(rig.submit(two).body).at("jobs").as_array();
  HttpRequest cancel =
      request("POST", "/v1/jobs/" + std::string(jobs[0].at("id").as_string()) + "/cancel");
  cancel.authorization = "Bearer secret";
  std::string route;
  EXPECT_EQ(rig.api.handle(cancel, route).status, 202);
  EXPECT_EQ(
      rig.submit(R"({"name":"c","base":{"n":100,"box":[6,6],"settle":{"max_time":10}}})").status,
      202);
  EXPECT_DOUBLE_EQ(jobParticleSteps(R"({"n":100,"dt":1e-4,"settle":{"max_time":10}})"), 1e7);
  EXPECT_EQ(jobParticleSteps(R"({"probe":"speed-accuracy"})"), 0.0);
}

TEST(TokenFile, CreatedOnceWithMode0600AndReadBack) {
  TempDir dir("granular-token");
  bool created = false;
  const std::string token = loadOrCreateToken(dir.path, created);
  EXPECT_TRUE(created);
  EXPECT_EQ(token.size(), 2u * kTokenBytes);
  EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos) << token;
  struct stat st {};
  ASSERT_EQ(::lstat((dir.path / "token").c_str(), &st), 0);
  EXPECT_TRUE(S_ISREG(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(loadOrCreateToken(dir.path, created), token);
  EXPECT_FALSE(created);
  EXPECT_NE(randomToken(), randomToken());
  // no temporary left beside it
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path)) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(TokenFile, RefusesSymlinksOtherFilesAndOpenModes) {
  TempDir dir("granular-token-bad");
  const fs::path token = dir.path / "token";
  auto refused = [&](const std::string& needle) {
    bool created = false;
    try {
      loadOrCreateToken(dir.path, created);
    } catch (const TokenFileError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(token.string()), std::string::npos) << e.what();
      return true;
    }
    return false;
  };
  { std::ofstream(dir.path / "planted") << "attacker\n"; }
  fs::create_symlink(dir.path / "planted", token);
  EXPECT_TRUE(refused("symlink"));
  fs::remove(token);
  fs::create_symlink(dir.path / "nothing", token);  // dangling: not followed, not created
  EXPECT_TRUE(refused("symlink"));
  EXPECT_FALSE(fs::exists(dir.path / "nothing"));
  fs::remove(token);
  fs::create_directory(token);
  EXPECT_TRUE(refused("not a regular file"));
  fs::remove(token);
  { std::ofstream(token) << "0123abcd\n"; }
  fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  EXPECT_TRUE(refused("0640"));
  fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write | fs::perms::others_read);
  EXPECT_TRUE(refused("0604"));
  fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write);
  bool created = true;
  EXPECT_EQ(loadOrCreateToken(dir.path, created), "0123abcd");
  EXPECT_FALSE(created);
  { std::ofstream(token, std::ios::trunc) << "\n"; }
  EXPECT_TRUE(refused("empty"));
}
