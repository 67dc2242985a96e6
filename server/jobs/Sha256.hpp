#pragma once
/// SHA-256 (FIPS 180-4) for job identities: hex digest of a byte string.

#include <string>
#include <string_view>

namespace granular::server {

/// Lower-case hex SHA-256 digest of `data` (64 characters).
std::string sha256Hex(std::string_view data);

}  // namespace granular::server
