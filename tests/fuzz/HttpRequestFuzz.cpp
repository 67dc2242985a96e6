/// libFuzzer target: raw bytes on a connection, through the request path of the daemon
/// without sockets. Beast's request parser with the server's limits (as in HttpServer.cpp),
/// the same conversion to HttpRequest (origin-form target parsed by Boost.URL, decoded query
/// parameters, Authorization header), then Api::handle over a real store in a temporary
/// directory (the engine's checks answered in process, StandInEngine.hpp), and the response
/// body drained (streamed bodies included). Api::handle never throws; a crash, a sanitizer
/// report or an uncaught exception is a bug.

#include <unistd.h>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/url/parse.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "StandInEngine.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/Store.hpp"
#include "http/Api.hpp"
#include "http/BeastRequest.hpp"
#include "http/HttpServer.hpp"
#include "jobs/JobManager.hpp"

namespace beast = boost::beast;
namespace http = beast::http;
namespace fs = std::filesystem;
using namespace granular::server;

namespace {

/// A store, a job manager that is never started, and the API over them.
struct Daemon {
  fs::path dir;
  std::unique_ptr<granular::schema::Store> store;
  Metrics metrics;
  LocalExecutor executor;
  std::unique_ptr<JobManager> jobs;
  std::unique_ptr<Api> api;
  HttpServerConfig limits;

  Daemon() {
    dir = fs::temp_directory_path() / ("granular-fuzz-http-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    store = std::make_unique<granular::schema::Store>((dir / "db.sqlite").string());
    JobManagerConfig jobConfig;
    jobConfig.dataDir = dir;
    jobConfig.worker = "/nonexistent";
    jobs = std::make_unique<JobManager>(*store, executor, metrics, jobConfig);
    ApiConfig config;
    config.planner.engineVersion = "fuzz";
    config.planner.engineChecks = granular::fuzz::standInEngine;
    config.query.maxSeconds = 0.05;
    config.query.maxRows = 50;
    // the corpus's requests name "Host: x": let them past the Host check to the handlers
    config.access.allowedHosts = {"x"};
    api = std::make_unique<Api>(*store, *jobs, metrics, config);
  }
  ~Daemon() {
    api.reset();
    jobs.reset();
    store.reset();
    std::error_code ignored;
    fs::remove_all(dir, ignored);
  }
};

}  // namespace

/// Inputs one store serves before a fresh one replaces it: what the accepted submissions
/// queue would otherwise grow without end, each listing slower than the last (and an input's
/// outcome ever more a matter of what came before it).
constexpr int kInputsPerStore = 1000;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static std::unique_ptr<Daemon> fresh;
  static int served = 0;
  if (!fresh || served++ == kInputsPerStore) {
    fresh.reset();  // its directory goes before the next one takes the same name
    fresh = std::make_unique<Daemon>();
    served = 0;
  }
  Daemon& daemon = *fresh;
  http::request_parser<http::string_body> parser;
  parser.eager(true);
  parser.body_limit(daemon.limits.maxBodyBytes);
  parser.header_limit(static_cast<std::uint32_t>(daemon.limits.maxHeaderBytes));
  beast::error_code ec;
  std::size_t used = 0;
  while (used < size && !parser.is_done()) {
    const std::size_t n = parser.put(boost::asio::buffer(data + used, size - used), ec);
    if (ec == http::error::need_more) break;
    if (ec) return 0;
    if (n == 0) break;
    used += n;
  }
  if (!parser.is_done()) {
    if (!parser.got_some()) return 0;  // nothing parsed: Beast's put_eof requires some input
    parser.put_eof(ec);
    if (ec || !parser.is_done()) return 0;
  }
  HttpRequest request;
  if (!toRequest(parser.get(), request)) return 0;
  std::string route;
  const HttpResponse response = daemon.api->handle(request, route);
  if (response.status < 100 || response.status > 599) std::abort();
  static_cast<void>(response.collectBody());
  return 0;
}
