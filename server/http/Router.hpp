#pragma once
/// Routing as a pure function (after the Boost.Beast advanced server): a table of
/// (method, pattern, handler) rows; `route` maps a request to a response with no I/O of its own.

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "HttpTypes.hpp"

namespace granular::server {

/// Values captured from a pattern's `{name}` segments.
using PathParams = std::map<std::string, std::string>;

/// A handler takes the request and its path parameters and returns the response.
using Handler = std::function<HttpResponse(const HttpRequest&, const PathParams&)>;

/// One row of the route table as written: its method and pattern ("GET", "/v1/jobs/{id}").
struct RouteName {
  std::string method;
  std::string pattern;
};

/// The route table. Patterns are '/'-separated; a segment `{id}` captures a whole segment,
/// `{name}.svg` captures what precedes a literal suffix.
class Router {
 public:
  /// Adds one row of the table.
  void add(std::string method, std::string pattern, Handler handler);

  /// Dispatches: the handler's response, 404 for an unknown path, 405 (with Allow) for a known
  /// path with another method. `routeOut`, if given, receives the matched pattern (for metrics;
  /// "unmatched" otherwise).
  HttpResponse route(const HttpRequest& request, std::string* routeOut = nullptr) const;

  /// The rows of the table in the order they were added (the OpenAPI document is checked
  /// against them).
  std::vector<RouteName> routes() const;

 private:
  struct Segment {
    std::string literal;  ///< text to match, or the suffix after a capture
    std::string capture;  ///< parameter name; empty for a literal segment
  };
  struct Route {
    std::string method;
    std::string pattern;
    std::vector<Segment> segments;
    Handler handler;
  };
  static bool match(const Route& route, const std::vector<std::string>& parts, PathParams& out);
  std::vector<Route> m_routes;
};

/// Splits a path into its non-empty segments ("/v1/jobs/x" → {"v1","jobs","x"}).
std::vector<std::string> splitPath(const std::string& path);

}  // namespace granular::server
