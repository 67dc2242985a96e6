#include "Router.hpp"

#include <set>

namespace granular::server {

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::string current;
  for (char ch : path) {
    if (ch == '/') {
      if (!current.empty()) parts.push_back(std::move(current));
      current.clear();
    } else {
      current += ch;
    }
  }
  if (!current.empty()) parts.push_back(std::move(current));
  return parts;
}

void Router::add(std::string method, std::string pattern, Handler handler) {
  Route route{std::move(method), pattern, {}, std::move(handler)};
  for (const std::string& part : splitPath(pattern)) {
    Segment segment;
    if (!part.empty() && part.front() == '{') {
      const auto close = part.find('}');
      segment.capture = part.substr(1, close - 1);
      segment.literal = part.substr(close + 1);
    } else {
      segment.literal = part;
    }
    route.segments.push_back(std::move(segment));
  }
  m_routes.push_back(std::move(route));
}

bool Router::match(const Route& route, const std::vector<std::string>& parts, PathParams& out) {
  if (route.segments.size() != parts.size()) return false;
  PathParams captured;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Segment& segment = route.segments[k];
    const std::string& part = parts[k];
    if (segment.capture.empty()) {
      if (part != segment.literal) return false;
      continue;
    }
    const std::size_t suffix = segment.literal.size();
    if (part.size() <= suffix || part.compare(part.size() - suffix, suffix, segment.literal) != 0) {
      return false;
    }
    captured[segment.capture] = part.substr(0, part.size() - suffix);
  }
  out = std::move(captured);
  return true;
}

std::vector<std::pair<std::string, std::string>> Router::table() const {
  std::vector<std::pair<std::string, std::string>> rows;
  for (const Route& route : m_routes) rows.emplace_back(route.method, route.pattern);
  return rows;
}

HttpResponse Router::route(const HttpRequest& request, std::string* routeOut) const {
  const auto parts = splitPath(request.path);
  std::set<std::string> allowed;
  std::string pattern;
  for (const Route& route : m_routes) {
    PathParams params;
    if (!match(route, parts, params)) continue;
    if (route.method == request.method) {
      if (routeOut != nullptr) *routeOut = route.pattern;
      return route.handler(request, params);
    }
    allowed.insert(route.method);
    pattern = route.pattern;
  }
  if (allowed.empty()) {
    if (routeOut != nullptr) *routeOut = "unmatched";
    constexpr std::size_t kMaxEchoedPath = 200;
    return errorResponse(404, "not_found",
                         "no such path: " + request.path.substr(0, kMaxEchoedPath));
  }
  if (routeOut != nullptr) *routeOut = pattern;
  std::string allow;
  for (const auto& method : allowed) allow += (allow.empty() ? "" : ", ") + method;
  auto response = errorResponse(405, "method_not_allowed",
                                request.method + " is not allowed here; allowed: " + allow);
  response.headers.emplace_back("Allow", allow);
  return response;
}

}  // namespace granular::server
