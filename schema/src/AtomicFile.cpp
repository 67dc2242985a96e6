#include "granular/schema/AtomicFile.hpp"

#include <algorithm>
#include <cctype>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <random>
#include <system_error>

namespace granular::schema {

namespace fs = std::filesystem;

namespace {

std::string reason(int error) { return std::strerror(error); }

/// A name no one can guess ahead: 64 random bits in hex.
std::string randomSuffix() {
  std::random_device device;
  const auto bits = (static_cast<unsigned long long>(device()) << 32) ^ device();
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", bits);
  return text;
}

}  // namespace

bool FileWriteError::diskFull() const { return m_error == ENOSPC || m_error == EDQUOT; }

bool isNoSpaceError(const std::exception& error) {
  if (const auto* write = dynamic_cast<const FileWriteError*>(&error)) return write->diskFull();
  if (const auto* system = dynamic_cast<const std::system_error*>(&error)) {
    const std::error_code& code = system->code();
    return code == std::errc::no_space_on_device ||
           (code.category() == std::generic_category() && code.value() == EDQUOT) ||
           (code.category() == std::system_category() && code.value() == EDQUOT);
  }
  return false;
}

std::string noSpaceMessage(const std::string& what) {
  std::string lower = what;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.find("no space left on device") != std::string::npos) return what;
  return "no space left on device: " + what;
}

AtomicFile::AtomicFile(fs::path path, mode_t mode) : m_path(std::move(path)) {
  for (int attempt = 0; attempt < 8 && m_fd < 0; ++attempt) {
    m_temporary = m_path;
    m_temporary += ".tmp-" + randomSuffix();
    m_fd = ::open(m_temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
    if (m_fd < 0 && errno != EEXIST) break;
  }
  if (m_fd < 0) {
    const int error = errno;
    throw FileWriteError("cannot create " + m_temporary.string() + ": " + reason(error), error);
  }
}

AtomicFile::~AtomicFile() {
  if (m_fd >= 0) {
    ::close(m_fd);
    ::unlink(m_temporary.c_str());
  }
}

void AtomicFile::fail(const std::string& what, int error) {
  ::close(m_fd);
  m_fd = -1;
  ::unlink(m_temporary.c_str());
  throw FileWriteError("cannot " + what + " " + m_path.string() + ": " + reason(error), error);
}

void AtomicFile::write(std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(m_fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("write", n < 0 ? errno : ENOSPC);
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void AtomicFile::commit() {
  if (::fsync(m_fd) != 0) fail("flush", errno);
  const int fd = m_fd;
  m_fd = -1;
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(m_temporary.c_str());
    throw FileWriteError("cannot close " + m_path.string() + ": " + reason(error), error);
  }
  if (::rename(m_temporary.c_str(), m_path.c_str()) != 0) {
    const int error = errno;
    ::unlink(m_temporary.c_str());
    throw FileWriteError(
        "cannot rename " + m_temporary.string() + " to " + m_path.string() + ": " + reason(error),
        error);
  }
  // the rename itself durable: the directory's entry
  const fs::path dir = m_path.has_parent_path() ? m_path.parent_path() : fs::path(".");
  const int dirFd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dirFd >= 0) {
    ::fsync(dirFd);
    ::close(dirFd);
  }
}

void writeFileAtomically(const fs::path& path, std::string_view bytes, mode_t mode) {
  AtomicFile file(path, mode);
  file.write(bytes);
  file.commit();
}

}  // namespace granular::schema
