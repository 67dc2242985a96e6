#pragma once
/// SHA-256 for job and study identities: the hex digest of a byte string, by OpenSSL's
/// libcrypto.

#include <string>
#include <string_view>

namespace granular::server {

/// Lower-case hex SHA-256 digest of `data` (64 characters). Throws std::runtime_error if
/// libcrypto fails (it does not for in-memory input).
std::string sha256Hex(std::string_view data);

}  // namespace granular::server
