#include "Metrics.hpp"

#include <sstream>
#include <tuple>

namespace granular::server {

void Metrics::recordRequest(const std::string& method, const std::string& route, int status,
                            double seconds) {
  std::lock_guard lock(m_mutex);
  ++m_requests[{method, route, status}];
  Histogram& h = m_latency[route];
  for (std::size_t k = 0; k < kLatencyBuckets.size(); ++k) {
    if (seconds <= kLatencyBuckets[k]) ++h.buckets[k];
  }
  ++h.count;
  h.sum += seconds;
}

void Metrics::jobIngested(double seconds, std::int64_t contacts) {
  std::lock_guard lock(m_mutex);
  ++m_ingests;
  m_ingestedContacts += static_cast<std::uint64_t>(contacts);
  m_ingestSeconds += seconds;
}

std::string Metrics::render() const {
  std::ostringstream out;
  std::lock_guard lock(m_mutex);
  out << "# HELP granular_http_requests_total HTTP requests served.\n"
      << "# TYPE granular_http_requests_total counter\n";
  for (const auto& [key, count] : m_requests) {
    const auto& [method, route, status] = key;
    out << "granular_http_requests_total{method=\"" << method << "\",route=\"" << route
        << "\",status=\"" << status << "\"} " << count << "\n";
  }
  out << "# HELP granular_http_request_duration_seconds Time to produce a response.\n"
      << "# TYPE granular_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : m_latency) {
    for (std::size_t k = 0; k < kLatencyBuckets.size(); ++k) {
      out << "granular_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\""
          << kLatencyBuckets[k] << "\"} " << h.buckets[k] << "\n";
    }
    out << "granular_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} "
        << h.count << "\n";
    out << "granular_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum
        << "\n";
    out << "granular_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.count
        << "\n";
  }
  out << "# HELP granular_workers_started_total Worker processes started.\n"
      << "# TYPE granular_workers_started_total counter\n"
      << "granular_workers_started_total " << m_workersStarted.load() << "\n"
      << "# HELP granular_workers_crashed_total Worker processes that ended abnormally.\n"
      << "# TYPE granular_workers_crashed_total counter\n"
      << "granular_workers_crashed_total " << m_workersCrashed.load() << "\n"
      << "# HELP granular_ingests_total Job results ingested into the store.\n"
      << "# TYPE granular_ingests_total counter\n"
      << "granular_ingests_total " << m_ingests.load() << "\n"
      << "# HELP granular_ingested_contacts_total Contacts ingested into the store.\n"
      << "# TYPE granular_ingested_contacts_total counter\n"
      << "granular_ingested_contacts_total " << m_ingestedContacts.load() << "\n"
      << "# HELP granular_ingest_seconds_total Time spent ingesting results.\n"
      << "# TYPE granular_ingest_seconds_total counter\n"
      << "granular_ingest_seconds_total " << m_ingestSeconds << "\n";
  return out.str();
}

}  // namespace granular::server
