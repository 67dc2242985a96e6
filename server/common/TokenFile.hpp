#pragma once
/// The daemon's bearer token in DATA/token: created on the first start (random, mode 0600),
/// read back on later ones, refused when someone else could have planted or read it.

#include <filesystem>
#include <stdexcept>
#include <string>

namespace granular::server {

/// The token file is unusable: a symlink, not a regular file, open to group or others,
/// unreadable or empty. The message names the file and what to do.
class TokenFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bytes of randomness in a generated token (hex: twice as many characters).
inline constexpr int kTokenBytes = 32;

/// A new token: kTokenBytes from OpenSSL's RAND_bytes, in lower-case hex. Throws
/// std::runtime_error if the generator fails.
std::string randomToken();

/// Reads the first line of `path` (trimmed) after checking it is a regular file (not followed
/// through a symlink) that gives group and others no access. Throws TokenFileError.
std::string readPrivateTokenFile(const std::filesystem::path& path);

/// The token of the data directory `dataDir`: DATA/token read by readPrivateTokenFile, or, when
/// no such file exists, a randomToken() written there atomically with mode 0600 (the caller
/// holds the data directory's lock). `created` tells which. Throws TokenFileError or
/// schema::FileWriteError.
std::string loadOrCreateToken(const std::filesystem::path& dataDir, bool& created);

}  // namespace granular::server
