#pragma once
/// The HTTP/1.1 server (Boost.Asio + Boost.Beast, keep-alive, C++20 coroutines). It converts
/// Beast messages to HttpRequest/HttpResponse and back; everything else is Api's.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <system_error>

#include "Api.hpp"
#include "common/Metrics.hpp"

namespace granular::server {

/// Limits and threads of the server.
struct HttpServerConfig {
  std::size_t maxBodyBytes = 1 << 20;     ///< larger request bodies get 413
  std::size_t maxHeaderBytes = 16 << 10;  ///< larger request headers get 431
  double idleTimeoutSeconds = 60.0;       ///< a keep-alive connection idle this long is closed
  int threads = 4;                        ///< threads running the I/O context
};

/// Serves Api over HTTP until a termination signal.
class HttpServer {
 public:
  HttpServer(const Api& api, Metrics& metrics, HttpServerConfig config);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Binds HOST:PORT (port 0: any free port); `bound` receives the address actually bound.
  std::error_code listen(const std::string& host, std::uint16_t port, std::string& bound);
  /// Serves until SIGTERM or SIGINT arrives (returns its number) or stop() is called (0).
  int run();
  /// Stops run() from another thread.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// True for 127.0.0.0/8, ::1 and "localhost".
bool isLoopbackHost(const std::string& host);

}  // namespace granular::server
