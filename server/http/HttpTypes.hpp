#pragma once
/// Transport-neutral request and response types: what the route handlers see and return.
/// Beast types never leave server/http/HttpServer.cpp; these are plain values, so handlers and
/// the router are tested without sockets.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace granular::server {

/// A parsed HTTP request.
struct HttpRequest {
  std::string method;                        ///< "GET", "POST", ...
  std::string path;                          ///< decoded path, no query
  std::map<std::string, std::string> query;  ///< decoded query parameters (last one wins)
  std::string body;
  std::string authorization;          ///< the Authorization header, "" if absent
  std::optional<std::string> host;    ///< the Host header, if present
  std::optional<std::string> origin;  ///< the Origin header, if present
};

/// Produces a streamed body piece by piece: appends the next piece to `out` and returns true
/// while more may follow, false once the body is complete (the last piece may be in `out`).
using BodyProducer = std::function<bool(std::string& out)>;

/// A response: a whole body or a streamed one (sent with chunked transfer encoding).
struct HttpResponse {
  int status = 200;
  std::string contentType = "application/json";
  std::string body;
  BodyProducer stream;  ///< if set, `body` is ignored
  std::vector<std::pair<std::string, std::string>> headers;

  /// Drains a streamed body into one string (tests; small bodies).
  std::string collectBody() const;
};

/// `{"error": {"code", "message", "field"?}}` with the given status.
HttpResponse errorResponse(int status, const std::string& code, const std::string& message,
                           const std::optional<std::string>& field = std::nullopt);

/// A JSON body (already serialised) with a status.
HttpResponse jsonResponse(int status, std::string json);

}  // namespace granular::server
