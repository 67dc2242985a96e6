#pragma once
/// Where granulard listens: the parsed form of `--server URL` / GRANCTL_SERVER.

#include <string>

namespace granular::client {

/// The default server: the local daemon's default listen address.
inline constexpr const char* kDefaultServer = "http://127.0.0.1:8470";

/// A parsed `http://HOST[:PORT][/PREFIX]` URL.
struct ServerAddress {
  std::string url;       ///< as given (normalised: scheme added, trailing '/' removed)
  std::string host;      ///< host name or address, without brackets for IPv6
  std::string port;      ///< port as text ("80" when the URL has none)
  std::string basePath;  ///< path prefix every request target starts with; "" or "/x/y"

  /// Parses `text`; a missing scheme means http. Throws ClientError (usage) for anything else
  /// (https, user info, query or fragment, a bad port).
  static ServerAddress parse(const std::string& text);

  /// The Host header value: host, with ":port" unless it is 80.
  std::string hostHeader() const;
};

}  // namespace granular::client
