#pragma once
/// Who may use granulard's API and how much: the checks every request passes before it is routed
/// (its Host, its Origin, its bearer token) and the quotas a submission passes before it is
/// stored. Pure functions of the request and the configuration, tested without sockets.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "HttpTypes.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// The limits on what one token (with no authentication: everyone, one shared bucket) may ask.
struct QuotaLimits {
  static constexpr int kDefaultMaxThreadsPerJob = 64;
  static constexpr double kDefaultMaxQueuedParticleSteps = 1e12;
  /// The largest `threads` of one job (engine threads, or MPI ranks of a LAMMPS job).
  int maxThreadsPerJob = kDefaultMaxThreadsPerJob;
  /// The largest sum over queued and running jobs of n × settle.max_time / dt.
  double maxQueuedParticleSteps = kDefaultMaxQueuedParticleSteps;
};

/// Settings of the access checks.
struct AccessConfig {
  std::string token;  ///< bearer token; empty: no authentication
  /// The address granulard listens on: its own origin is http://listenHost:listenPort. A
  /// wildcard host (0.0.0.0, ::) accepts every IP literal as Host.
  std::string listenHost = "127.0.0.1";
  std::uint16_t listenPort = 0;
  /// Further names the daemon is reached by (`name` at any port, or `name:port`).
  std::vector<std::string> allowedHosts;
  QuotaLimits quota;
};

/// The checks before routing, in order: the Host header (403 bad_host: DNS rebinding), the
/// Origin header (403 forbidden_origin: cross-site requests), the token (401 unauthorized,
/// except for GET /healthz and the dashboard's files). Returns the refusal, or nothing.
std::optional<HttpResponse> checkAccess(const AccessConfig& config, const HttpRequest& request);

/// True when `host` (a Host header value: name or IP literal, optional port, IPv6 in brackets)
/// names this daemon: the listen address, a loopback name (localhost, 127.0.0.0/8, [::1]) or an
/// allowed host, each with the listen port (an allowed host without a port: any port), or any
/// IP literal with the listen port when listening on a wildcard address.
bool acceptableHost(const AccessConfig& config, const std::string& host);

/// True when `origin` is the daemon's own origin for this request: http://HOST where HOST is
/// acceptable and, when the request names its Host, that same Host; https://HOST likewise, but
/// only for a name of allowedHosts (a TLS proxy in front of the daemon).
bool acceptableOrigin(const AccessConfig& config, const std::string& origin,
                      const std::optional<std::string>& host);

/// True for the requests that need no token: GET /healthz (liveness probes), GET / and GET
/// /web/{name} (the dashboard's files; every piece of data the page shows comes from the API,
/// which needs it).
bool isOpenRequest(const HttpRequest& request);

/// n × settle.max_time / dt of a job's stored canonical params (0 for a job that pours nothing,
/// e.g. the probe job of a speed-accuracy study).
double jobParticleSteps(const std::string& params);

/// The quota checks of a submission whose planned jobs are `planned`: every job's threads
/// within maxThreadsPerJob, and the particle-steps of the jobs it would queue (those not already
/// queued, running or succeeded) plus those of the jobs queued or running now within
/// maxQueuedParticleSteps. Returns 429 quota_exceeded naming the limit, or nothing.
std::optional<HttpResponse> checkQuota(const QuotaLimits& limits,
                                       const std::vector<schema::NewJob>& planned,
                                       schema::Store& store);

/// Compares two strings in time that depends only on their lengths, not their contents.
bool constantTimeEquals(const std::string& a, const std::string& b);

}  // namespace granular::server
