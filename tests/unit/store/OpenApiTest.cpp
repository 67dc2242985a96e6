/// The embedded OpenAPI document against the router: the same routes both ways, the path
/// parameters of each operation those its pattern captures, and the document served as it is.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <boost/json.hpp>
#include <cctype>
#include <filesystem>
#include <set>
#include <string>

#include "executors/Executor.hpp"
#include "http/Api.hpp"
#include "http/OpenApiDocument.hpp"
#include "jobs/JobManager.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;
using namespace granular::server;

namespace {

/// An Api over a store in a fresh directory, with a job manager that is never started.
struct OpenApiRig {
  explicit OpenApiRig(const std::string& token)
      : dir(fs::temp_directory_path() / ("granular-openapi-" + std::to_string(::getpid()))),
        store(prepare(dir)),
        jobs(store, executor, metrics, {}),
        api(store, jobs, metrics, config(token)) {}
  ~OpenApiRig() { fs::remove_all(dir); }
  OpenApiRig(const OpenApiRig&) = delete;
  OpenApiRig& operator=(const OpenApiRig&) = delete;
  static std::string prepare(const fs::path& dir) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    return (dir / "db.sqlite").string();
  }
  static ApiConfig config(const std::string& token) {
    ApiConfig c;
    c.token = token;
    return c;
  }
  fs::path dir;
  schema::Store store;
  Metrics metrics;
  LocalExecutor executor;
  JobManager jobs;
  Api api;
};

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}

/// "METHOD PATTERN" of every operation under the document's `paths`.
std::set<std::string> documentedRoutes(const json::object& document) {
  static const std::set<std::string> kMethods = {"get",     "put",  "post",  "delete",
                                                 "options", "head", "patch", "trace"};
  std::set<std::string> out;
  for (const auto& [path, item] : document.at("paths").as_object()) {
    for (const auto& [key, operation] : item.as_object()) {
      if (kMethods.contains(std::string(key))) {
        out.insert(upper(std::string(key)) + " " + std::string(path));
      }
    }
  }
  return out;
}

/// The `{name}` captures of a pattern, in order.
std::set<std::string> captures(const std::string& pattern) {
  std::set<std::string> out;
  for (std::size_t open = pattern.find('{'); open != std::string::npos;
       open = pattern.find('{', open + 1)) {
    out.insert(pattern.substr(open + 1, pattern.find('}', open) - open - 1));
  }
  return out;
}

}  // namespace

TEST(OpenApi, EveryRouteIsDocumentedAndEveryDocumentedPathIsARoute) {
  OpenApiRig rig("");
  const json::object document = json::parse(openApiDocument()).as_object();
  EXPECT_EQ(document.at("openapi").as_string().subview(0, 4), "3.1.");
  std::set<std::string> routed;
  for (const RouteName& route : rig.api.routes()) {
    EXPECT_TRUE(routed.insert(route.method + " " + route.pattern).second)
        << "the router has " << route.method << " " << route.pattern << " twice";
  }
  const std::set<std::string> documented = documentedRoutes(document);
  for (const auto& r : routed) EXPECT_TRUE(documented.contains(r)) << r << " is not documented";
  for (const auto& r : documented) EXPECT_TRUE(routed.contains(r)) << r << " is not a route";
  EXPECT_GE(routed.size(), 20u);
}

TEST(OpenApi, PathParametersAreThePatternsCaptures) {
  const json::object document = json::parse(openApiDocument()).as_object();
  for (const auto& [path, item] : document.at("paths").as_object()) {
    for (const auto& [method, operation] : item.as_object()) {
      std::set<std::string> inPath;
      if (const auto* params = operation.as_object().if_contains("parameters")) {
        for (const auto& p : params->as_array()) {
          if (p.at("in") == "path") inPath.insert(std::string(p.at("name").as_string()));
        }
      }
      EXPECT_EQ(inPath, captures(std::string(path))) << method << " " << path;
    }
  }
}

TEST(OpenApi, TheDocumentIsServedBehindTheToken) {
  OpenApiRig rig("secret");
  HttpRequest request;
  request.method = "GET";
  request.path = "/v1/openapi.json";
  std::string route;
  EXPECT_EQ(rig.api.handle(request, route).status, 401);
  request.authorization = "Bearer secret";
  const HttpResponse response = rig.api.handle(request, route);
  EXPECT_EQ(response.status, 200);
  EXPECT_EQ(response.contentType, "application/json");
  EXPECT_EQ(response.collectBody(), openApiDocument());
  EXPECT_EQ(route, "/v1/openapi.json");
}
