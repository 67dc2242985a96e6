#pragma once
/// The responses of a study that are expensive to make (its aggregated results, its plots, its
/// report), kept until the study's jobs change. Each entry holds the fingerprint it was made
/// at: the daemon's build and Store::studyFingerprint. A lookup under another fingerprint
/// misses, so a job that finishes, fails or is requeued makes the next request compute afresh,
/// and so does a daemon of another build. Two levels: the most recently used `capacity`
/// entries in memory, and every entry in the store's study_cache table (when a store is given),
/// so that a restarted daemon serves them without recomputing. Thread-safe.

#include <cstddef>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "HttpTypes.hpp"

namespace granular::schema {
class Store;
}

namespace granular::server {

class StudyCache {
 public:
  explicit StudyCache(std::size_t capacity = 256, schema::Store* store = nullptr)
      : m_capacity(capacity), m_store(store) {}

  /// The response stored for the study under `name` (e.g. "results", "plot fig4") when it was
  /// made at this fingerprint: from memory, else from the store.
  std::optional<HttpResponse> find(const std::string& studyId, const std::string& name,
                                   const std::string& fingerprint);

  /// Stores a whole (not streamed) response in memory and in the store; replaces what the
  /// name held. A store that refuses the write (a full disk) leaves the memory entry: the
  /// response is still served, and made again after a restart.
  void put(const std::string& studyId, const std::string& name, const std::string& fingerprint,
           const HttpResponse& response);

  /// Entries held in memory now.
  std::size_t size() const;

 private:
  struct Entry {
    std::string fingerprint;
    HttpResponse response;
    std::list<std::string>::iterator use;  ///< its place in m_uses
  };
  void remember(const std::string& key, const std::string& fingerprint,
                const HttpResponse& response);
  std::size_t m_capacity;
  schema::Store* m_store;
  mutable std::mutex m_mutex;
  std::map<std::string, Entry> m_entries;
  std::list<std::string> m_uses;  ///< keys, most recently used first
};

}  // namespace granular::server
