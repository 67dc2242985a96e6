#include "TokenFile.hpp"

#include <fcntl.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "granular/schema/AtomicFile.hpp"

namespace granular::server {

namespace fs = std::filesystem;

namespace {

/// The largest token file read (a token is one short line).
constexpr std::size_t kMaxTokenFileBytes = 4096;

std::string modeText(mode_t mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

}  // namespace

std::string randomToken() {
  unsigned char bytes[kTokenBytes];
  if (RAND_bytes(bytes, kTokenBytes) != 1) {
    throw std::runtime_error("the random generator (OpenSSL RAND_bytes) failed");
  }
  static const char* kHex = "0123456789abcdef";
  std::string token;
  for (const unsigned char b : bytes) {
    token += kHex[b >> 4];
    token += kHex[b & 15];
  }
  return token;
}

std::string readPrivateTokenFile(const fs::path& path) {
  const std::string name = path.string();
  // O_NOFOLLOW: a symlink fails with ELOOP; O_NONBLOCK: a FIFO planted there cannot hang us
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    if (error == ELOOP) {
      throw TokenFileError("the token file " + name +
                           " is a symlink; remove it (granulard then creates a new token)");
    }
    throw TokenFileError("cannot open the token file " + name + ": " + std::strerror(error));
  }
  struct stat st {};
  std::string text;
  std::string problem;
  if (::fstat(fd, &st) != 0) {
    problem = std::string("cannot stat it: ") + std::strerror(errno);
  } else if (!S_ISREG(st.st_mode)) {
    problem = "is not a regular file; remove it (granulard then creates a new token)";
  } else if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    problem = "has mode " + modeText(st.st_mode) +
              ", open to group or others: anyone who read it may hold the token; "
              "chmod 600 it (or remove it for a new token)";
  } else {
    char buffer[kMaxTokenFileBytes];
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) problem = std::string("cannot be read: ") + std::strerror(errno);
    if (n > 0) text.assign(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  if (!problem.empty()) throw TokenFileError("the token file " + name + " " + problem);
  text = text.substr(0, text.find('\n'));
  const auto begin = text.find_first_not_of(" \t\r");
  const auto end = text.find_last_not_of(" \t\r");
  text = begin == std::string::npos ? "" : text.substr(begin, end - begin + 1);
  if (text.empty()) {
    throw TokenFileError("the token file " + name +
                         " is empty; remove it (granulard then creates a new token)");
  }
  return text;
}

std::string loadOrCreateToken(const fs::path& dataDir, bool& created) {
  const fs::path path = dataDir / "token";
  struct stat st {};
  created = false;
  if (::lstat(path.c_str(), &st) == 0) return readPrivateTokenFile(path);
  if (errno != ENOENT) {
    throw TokenFileError("cannot inspect the token file " + path.string() + ": " +
                         std::strerror(errno));
  }
  const std::string token = randomToken();
  // a temporary created O_EXCL | O_NOFOLLOW with mode 0600, renamed into place
  schema::writeFileAtomically(path, token + "\n", 0600);
  created = true;
  return token;
}

}  // namespace granular::server
