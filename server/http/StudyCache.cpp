#include "StudyCache.hpp"

namespace granular::server {

std::optional<HttpResponse> StudyCache::find(const std::string& key,
                                             const std::string& fingerprint) {
  std::lock_guard lock(m_mutex);
  auto it = m_entries.find(key);
  if (it == m_entries.end() || it->second.fingerprint != fingerprint) return std::nullopt;
  m_uses.splice(m_uses.begin(), m_uses, it->second.use);
  return it->second.response;
}

void StudyCache::put(const std::string& key, const std::string& fingerprint,
                     const HttpResponse& response) {
  if (response.stream || m_capacity == 0) return;
  std::lock_guard lock(m_mutex);
  if (auto it = m_entries.find(key); it != m_entries.end()) {
    m_uses.erase(it->second.use);
    m_entries.erase(it);
  }
  while (m_entries.size() >= m_capacity) {
    m_entries.erase(m_uses.back());
    m_uses.pop_back();
  }
  m_uses.push_front(key);
  m_entries.emplace(key, Entry{fingerprint, response, m_uses.begin()});
}

std::size_t StudyCache::size() const {
  std::lock_guard lock(m_mutex);
  return m_entries.size();
}

}  // namespace granular::server
