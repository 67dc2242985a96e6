#include "StudyCache.hpp"

#include "granular/schema/Store.hpp"

namespace granular::server {

namespace {

std::string keyOf(const std::string& studyId, const std::string& name) {
  return studyId + " " + name;
}

}  // namespace

std::optional<HttpResponse> StudyCache::find(const std::string& studyId, const std::string& name,
                                             const std::string& fingerprint) {
  const std::string key = keyOf(studyId, name);
  {
    std::lock_guard lock(m_mutex);
    auto it = m_entries.find(key);
    if (it != m_entries.end() && it->second.fingerprint == fingerprint) {
      m_uses.splice(m_uses.begin(), m_uses, it->second.use);
      return it->second.response;
    }
  }
  if (m_store == nullptr) return std::nullopt;
  const auto stored = m_store->findStudyCache(studyId, name, fingerprint);
  if (!stored) return std::nullopt;
  HttpResponse response;
  response.contentType = stored->contentType;
  response.body = stored->body;
  remember(key, fingerprint, response);
  return response;
}

void StudyCache::put(const std::string& studyId, const std::string& name,
                     const std::string& fingerprint, const HttpResponse& response) {
  // only a plain 200 with its body: what a restarted daemon can serve as it was
  if (response.stream || response.status != 200 || !response.headers.empty()) return;
  remember(keyOf(studyId, name), fingerprint, response);
  if (m_store == nullptr) return;
  try {
    m_store->putStudyCache(studyId, name, fingerprint, {response.contentType, response.body});
  } catch (const std::exception&) {
    // a store that cannot take the write (disk full, busy): memory still serves it
  }
}

void StudyCache::remember(const std::string& key, const std::string& fingerprint,
                          const HttpResponse& response) {
  if (m_capacity == 0) return;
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
