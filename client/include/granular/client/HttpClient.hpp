#pragma once
/// A blocking HTTP/1.1 client for granulard (Boost.Beast) that keeps its connection alive
/// between requests, with a time limit on every network operation.

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "granular/client/ServerAddress.hpp"

namespace granular::client {

/// Receives a streamed response body piece by piece.
using BodySink = std::function<void(std::string_view piece)>;

/// One response. `body` holds the exact bytes of the body (after chunked decoding) unless the
/// body went to a sink.
struct HttpResult {
  int status = 0;
  std::string contentType;
  std::string body;

  /// 200..299.
  bool ok() const { return status >= 200 && status < 300; }
};

/// Time limits of the client.
struct HttpTimeouts {
  std::chrono::seconds connect{10};
  std::chrono::seconds io{120};  ///< each read or write; a stalled server fails after this
};

/// A keep-alive connection to one server. Network failures (refused, unresolvable, timed out,
/// reset) throw ClientError with exit code 1 and a message naming the server; HTTP error
/// statuses are returned, not thrown.
class HttpClient {
 public:
  /// Largest body held in memory (responses streamed to a sink have no limit).
  static constexpr std::size_t kMaxBodyBytes = 512u << 20;

  HttpClient(ServerAddress server, std::string token, HttpTimeouts timeouts = {});
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  /// GET `target` (a path under the server's base path, with its query already encoded).
  HttpResult get(const std::string& target);
  /// POST a JSON body.
  HttpResult post(const std::string& target, const std::string& jsonBody);
  /// DELETE `target`.
  HttpResult del(const std::string& target);
  /// GET whose body, if the status is 2xx, is passed to `sink` as it arrives; any other
  /// status's body is collected into the result as usual.
  HttpResult getStreamed(const std::string& target, const BodySink& sink);

  /// The server this client talks to.
  const ServerAddress& server() const { return m_server; }

 private:
  struct Connection;
  enum class Method { Get, Post, Delete };
  HttpResult exchange(Method method, const std::string& target, const std::string& body,
                      const BodySink* sink);

  ServerAddress m_server;
  std::string m_token;
  HttpTimeouts m_timeouts;
  std::unique_ptr<Connection> m_connection;
};

/// Percent-encodes a query parameter value or a path segment (RFC 3986 unreserved kept).
std::string percentEncode(std::string_view text);

}  // namespace granular::client
