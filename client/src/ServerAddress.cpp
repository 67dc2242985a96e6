#include "granular/client/ServerAddress.hpp"

#include <boost/url/parse.hpp>
#include <boost/url/url_view.hpp>

#include "granular/client/ClientError.hpp"

namespace granular::client {

ServerAddress ServerAddress::parse(const std::string& text) {
  std::string normalised = text;
  if (normalised.find("://") == std::string::npos) normalised = "http://" + normalised;
  while (normalised.size() > 1 && normalised.back() == '/') normalised.pop_back();

  const auto parsed = boost::urls::parse_uri(normalised);
  if (!parsed) {
    throw usageError("--server " + text + " is not a URL (expected http://HOST:PORT)");
  }
  const boost::urls::url_view& url = *parsed;
  const std::string scheme(url.scheme());
  if (scheme == "https") {
    throw usageError("--server " + text +
                     ": https is not supported; put a TLS proxy or an SSH tunnel in front of "
                     "granulard and use its http:// address");
  }
  if (scheme != "http") {
    throw usageError("--server " + text + ": scheme " + scheme + " is not http");
  }
  if (url.has_userinfo() || url.has_query() || url.has_fragment()) {
    throw usageError("--server " + text +
                     ": only http://HOST[:PORT][/PREFIX] is accepted (no user, query or "
                     "fragment; the token comes from --token-file, GRANCTL_TOKEN or --data-dir)");
  }
  ServerAddress out;
  out.url = normalised;
  out.host = url.encoded_host_address().decode();
  if (out.host.size() > 2 && out.host.front() == '[' && out.host.back() == ']') {
    out.host = out.host.substr(1, out.host.size() - 2);
  }
  if (out.host.empty()) throw usageError("--server " + text + " has no host");
  if (url.has_port()) {
    const std::string port(url.port());
    const bool digits = !port.empty() && port.size() <= 5 &&
                        port.find_first_not_of("0123456789") == std::string::npos;
    if (!digits || std::stoi(port) < 1 || std::stoi(port) > 65535) {
      throw usageError("--server " + text + ": port " + port + " is not in 1..65535");
    }
    out.port = port;
  } else {
    out.port = "80";
  }
  out.basePath = url.encoded_path().decode();
  while (!out.basePath.empty() && out.basePath.back() == '/') out.basePath.pop_back();
  return out;
}

std::string ServerAddress::hostHeader() const {
  const bool ipv6 = host.find(':') != std::string::npos;
  std::string h = ipv6 ? "[" + host + "]" : host;
  if (port != "80") h += ":" + port;
  return h;
}

}  // namespace granular::client
