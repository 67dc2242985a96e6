#pragma once
/// The responses of a study that are expensive to make (its aggregated results, its plots),
/// kept until the study's jobs change. Each entry holds the study's fingerprint
/// (Store::studyFingerprint) when it was made; a lookup under another fingerprint misses, so
/// a job that finishes, fails or is requeued makes the next request compute afresh. Bounded:
/// past `capacity` entries the least recently used one goes. Thread-safe.

#include <cstddef>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "HttpTypes.hpp"

namespace granular::server {

class StudyCache {
 public:
  explicit StudyCache(std::size_t capacity = 256) : m_capacity(capacity) {}

  /// The response stored under key when it was made at this fingerprint.
  std::optional<HttpResponse> find(const std::string& key, const std::string& fingerprint);

  /// Stores a whole (not streamed) response; replaces what key held.
  void put(const std::string& key, const std::string& fingerprint, const HttpResponse& response);

  /// Entries held now.
  std::size_t size() const;

 private:
  struct Entry {
    std::string fingerprint;
    HttpResponse response;
    std::list<std::string>::iterator use;  ///< its place in m_uses
  };
  std::size_t m_capacity;
  mutable std::mutex m_mutex;
  std::map<std::string, Entry> m_entries;
  std::list<std::string> m_uses;  ///< keys, most recently used first
};

}  // namespace granular::server
