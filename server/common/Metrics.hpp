#pragma once
/// Counters and histograms for /metrics (Prometheus text format 0.0.4).

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

namespace granular::server {

/// Process-wide metrics. Thread-safe.
class Metrics {
 public:
  /// Upper bounds [s] of the request-latency histogram buckets.
  static constexpr std::array<double, 12> kLatencyBuckets = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0};

  /// Records one served request.
  void recordRequest(const std::string& method, const std::string& route, int status,
                     double seconds);
  void workerStarted() { ++m_workersStarted; }
  void workerCrashed() { ++m_workersCrashed; }
  void jobIngested(double seconds, std::int64_t contacts);

  /// The metrics owned here, as Prometheus text (the caller appends gauges it reads elsewhere).
  std::string render() const;

 private:
  struct Histogram {
    std::array<std::uint64_t, kLatencyBuckets.size()> buckets{};
    std::uint64_t count = 0;
    double sum = 0.0;
  };
  mutable std::mutex m_mutex;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> m_requests;
  std::map<std::string, Histogram> m_latency;  ///< by route
  std::atomic<std::uint64_t> m_workersStarted{0};
  std::atomic<std::uint64_t> m_workersCrashed{0};
  std::atomic<std::uint64_t> m_ingests{0};
  std::atomic<std::uint64_t> m_ingestedContacts{0};
  double m_ingestSeconds = 0.0;
};

}  // namespace granular::server
