#include "Access.hpp"

#include <algorithm>
#include <boost/asio/ip/address.hpp>
#include <boost/json.hpp>
#include <cctype>
#include <charconv>
#include <limits>
#include <sstream>

#include "Router.hpp"

namespace granular::server {

namespace json = boost::json;

namespace {

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

/// A Host value split into its name (lower case, IPv6 without brackets) and port (80 when
/// absent); false if malformed.
struct Authority {
  std::string name;
  std::uint16_t port = 80;
  bool hasPort = false;
};

bool parseAuthority(const std::string& text, Authority& out) {
  std::string rest;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos) return false;
    out.name = lower(text.substr(1, close - 1));
    rest = text.substr(close + 1);
  } else {
    const auto colon = text.find(':');
    out.name = lower(text.substr(0, colon));
    rest = colon == std::string::npos ? "" : text.substr(colon);
  }
  if (out.name.empty()) return false;
  if (rest.empty()) return true;
  if (rest.front() != ':' || rest.size() == 1) return false;
  unsigned port = 0;
  const auto r = std::from_chars(rest.data() + 1, rest.data() + rest.size(), port);
  if (r.ec != std::errc() || r.ptr != rest.data() + rest.size() || port > 65535) return false;
  out.port = static_cast<std::uint16_t>(port);
  out.hasPort = true;
  return true;
}

std::optional<boost::asio::ip::address> ipLiteral(const std::string& name) {
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(name, ec);
  if (ec) return std::nullopt;
  return address;
}

bool isLoopbackName(const std::string& name) {
  if (name == "localhost") return true;
  const auto address = ipLiteral(name);
  return address && address->is_loopback();
}

bool isWildcard(const std::string& host) {
  const auto address = ipLiteral(host);
  return host.empty() || (address && address->is_unspecified());
}

/// Two spellings of one IP address (or equal names) are the same host.
bool sameHost(const std::string& a, const std::string& b) {
  const auto x = ipLiteral(a);
  const auto y = ipLiteral(b);
  if (x && y) return *x == *y;
  return lower(a) == lower(b);
}

bool bearerMatches(const std::string& header, const std::string& token) {
  // the scheme name is case-insensitive (RFC 7235 section 2.1)
  static const std::string kScheme = "bearer ";
  const bool bearer =
      header.size() >= kScheme.size() &&
      std::equal(kScheme.begin(), kScheme.end(), header.begin(),
                 [](char a, char b) { return a == std::tolower(static_cast<unsigned char>(b)); });
  const std::string presented = bearer ? header.substr(kScheme.size()) : "";
  return constantTimeEquals(presented, token);
}

double numberAt(const json::object& object, const char* key) {
  const json::value* v = object.if_contains(key);
  return v != nullptr && v->is_number() ? v->to_number<double>() : 0.0;
}

std::string steps(double value) {
  std::ostringstream text;
  text.precision(4);
  text << value;
  return text.str();
}

constexpr std::size_t kMaxEchoed = 200;

}  // namespace

bool constantTimeEquals(const std::string& a, const std::string& b) {
  const std::size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t k = 0; k < n; ++k) {
    const unsigned char x = k < a.size() ? static_cast<unsigned char>(a[k]) : 0;
    const unsigned char y = k < b.size() ? static_cast<unsigned char>(b[k]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

bool acceptableHost(const AccessConfig& config, const std::string& host) {
  Authority authority;
  if (!parseAuthority(host, authority)) return false;
  for (const std::string& allowed : config.allowedHosts) {
    Authority entry;
    if (!parseAuthority(allowed, entry) || !sameHost(entry.name, authority.name)) continue;
    if (!entry.hasPort || entry.port == authority.port) return true;
  }
  if (authority.port != config.listenPort) return false;
  if (isLoopbackName(authority.name)) return true;
  if (isWildcard(config.listenHost)) return ipLiteral(authority.name).has_value();
  return sameHost(config.listenHost, authority.name);
}

bool acceptableOrigin(const AccessConfig& config, const std::string& origin,
                      const std::optional<std::string>& host) {
  static const std::string kHttp = "http://";
  static const std::string kHttps = "https://";
  const std::string scheme = lower(origin.substr(0, origin.find("://") + 3));
  if (scheme != kHttp && scheme != kHttps) return false;
  const std::string authority = origin.substr(scheme.size());
  if (authority.find('/') != std::string::npos || !acceptableHost(config, authority)) return false;
  // the daemon serves plain HTTP: an https page is its own only behind a TLS proxy that
  // forwards one of the --allowed-host names
  if (scheme == kHttps) {
    Authority a;
    const bool named =
        parseAuthority(authority, a) &&
        std::any_of(config.allowedHosts.begin(), config.allowedHosts.end(),
                    [&](const std::string& allowed) {
                      Authority entry;
                      return parseAuthority(allowed, entry) && sameHost(entry.name, a.name);
                    });
    if (!named) return false;
  }
  if (!host) return true;
  Authority a;
  Authority b;
  return parseAuthority(authority, a) && parseAuthority(*host, b) && sameHost(a.name, b.name) &&
         a.port == b.port;
}

bool isOpenRequest(const HttpRequest& request) {
  if (request.method != "GET") return false;
  if (request.path == "/healthz") return true;
  const auto parts = splitPath(request.path);
  return parts.empty() || (parts.size() == 2 && parts[0] == "web");
}

std::optional<HttpResponse> checkAccess(const AccessConfig& config, const HttpRequest& request) {
  if (request.host && !acceptableHost(config, *request.host)) {
    return errorResponse(403, "bad_host",
                         "Host " + request.host->substr(0, kMaxEchoed) +
                             " does not name this daemon; list the name with --allowed-host");
  }
  if (request.origin && !acceptableOrigin(config, *request.origin, request.host)) {
    return errorResponse(403, "forbidden_origin",
                         "requests from origin " + request.origin->substr(0, kMaxEchoed) +
                             " are refused; only the daemon's own pages may call it from a "
                             "browser");
  }
  if (config.token.empty() || isOpenRequest(request) ||
      bearerMatches(request.authorization, config.token)) {
    return std::nullopt;
  }
  auto response =
      errorResponse(401, "unauthorized", "a valid Authorization: Bearer token is required");
  response.headers.emplace_back("WWW-Authenticate", "Bearer");
  return response;
}

double jobParticleSteps(const std::string& params) {
  boost::system::error_code ec;
  const json::value v = json::parse(params, ec);
  if (ec || !v.is_object()) return 0.0;
  const json::object& spec = v.get_object();
  const json::value* settle = spec.if_contains("settle");
  const double n = numberAt(spec, "n");
  const double dt = numberAt(spec, "dt");
  const double maxTime =
      settle != nullptr && settle->is_object() ? numberAt(settle->get_object(), "max_time") : 0.0;
  if (!(n > 0.0) || !(dt > 0.0) || !(maxTime > 0.0)) return 0.0;
  return n * (maxTime / dt);
}

std::optional<HttpResponse> checkQuota(const QuotaLimits& limits,
                                       const std::vector<schema::NewJob>& planned,
                                       schema::Store& store) {
  double added = 0.0;
  for (const schema::NewJob& job : planned) {
    boost::system::error_code ec;
    const json::value v = json::parse(job.params, ec);
    if (!ec && v.is_object()) {
      const double threads = numberAt(v.get_object(), "threads");
      if (threads > limits.maxThreadsPerJob) {
        return errorResponse(429, "quota_exceeded",
                             "threads = " + steps(threads) + " (job " + job.sweep.substr(0, 200) +
                                 ") exceeds the daemon's --max-threads-per-job " +
                                 std::to_string(limits.maxThreadsPerJob),
                             "threads");
      }
    }
    const auto stored = store.job(job.id);
    const bool pendingOrDone = stored && (stored->state == schema::JobState::Queued ||
                                          stored->state == schema::JobState::Running ||
                                          stored->state == schema::JobState::Succeeded);
    if (!pendingOrDone) added += jobParticleSteps(job.params);
  }
  double queued = 0.0;
  for (const schema::JobState state : {schema::JobState::Queued, schema::JobState::Running}) {
    schema::JobFilter filter;
    filter.state = state;
    filter.limit = std::numeric_limits<int>::max();
    for (const auto& job : store.jobs(filter)) queued += jobParticleSteps(job.params);
  }
  if (added > 0.0 && queued + added > limits.maxQueuedParticleSteps) {
    return errorResponse(
        429, "quota_exceeded",
        "the study would queue " + steps(added) + " particle-steps (n x max_time / dt) on top of " +
            steps(queued) + " queued or running: " + steps(queued + added) +
            " > the daemon's --max-queued-particle-steps " + steps(limits.maxQueuedParticleSteps));
  }
  return std::nullopt;
}

}  // namespace granular::server
