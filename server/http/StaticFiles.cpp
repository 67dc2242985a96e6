#include "StaticFiles.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <system_error>

namespace granular::server {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxStaticName = 128;

/// The policy of the dashboard's page: scripts, styles, fetches and images from this origin
/// only (images also from blob: URLs, which carry the SVGs fetched with the token).
constexpr const char* kPagePolicy =
    "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; "
    "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";

/// Reads bytes [offset, offset + count) of a file; false if it cannot be read.
bool readRange(const fs::path& path, std::size_t offset, std::size_t count, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  in.seekg(static_cast<std::streamoff>(offset));
  out.assign(count, '\0');
  in.read(out.data(), static_cast<std::streamsize>(count));
  out.resize(static_cast<std::size_t>(in.gcount()));
  return !in.bad();
}

}  // namespace

std::string staticContentType(const std::string& name) {
  static const std::map<std::string, std::string> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".ico", "image/x-icon"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".txt", "text/plain; charset=utf-8"}};
  const auto dot = name.rfind('.');
  if (dot == std::string::npos) return {};
  std::string extension = name.substr(dot);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const auto it = kTypes.find(extension);
  return it == kTypes.end() ? std::string() : it->second;
}

bool isSafeStaticName(const std::string& name) {
  if (name.empty() || name.size() > kMaxStaticName || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

HttpResponse serveStaticFile(const fs::path& root, const std::string& name) {
  const auto notFound = [&] {
    return errorResponse(404, "not_found",
                         "no dashboard file " + name.substr(0, kMaxStaticName) +
                             (root.empty() ? " (granulard has no --web-root)" : ""));
  };
  const std::string type = staticContentType(name);
  if (root.empty() || !isSafeStaticName(name) || type.empty()) return notFound();
  std::error_code ec;
  const fs::path canonicalRoot = fs::canonical(root, ec);
  if (ec) return notFound();
  const fs::path file = fs::canonical(canonicalRoot / name, ec);
  if (ec || file.parent_path() != canonicalRoot) return notFound();  // a symlink out of root
  if (!fs::is_regular_file(file, ec) || ec) return notFound();
  const auto size = fs::file_size(file, ec);
  if (ec || size > kMaxStaticFileBytes) return notFound();
  HttpResponse response;
  if (!readRange(file, 0, static_cast<std::size_t>(size), response.body)) return notFound();
  response.contentType = type;
  response.headers.emplace_back("X-Content-Type-Options", "nosniff");
  response.headers.emplace_back("Cache-Control", "no-cache");
  if (type.starts_with("text/html")) {
    response.headers.emplace_back("Content-Security-Policy", kPagePolicy);
    response.headers.emplace_back("Referrer-Policy", "no-referrer");
  }
  return response;
}

HttpResponse serveWorkerLog(const std::vector<fs::path>& jobRoots, const std::string& jobId) {
  for (const fs::path& root : jobRoots) {
    const fs::path path = root / jobId / "worker.log";
    std::error_code ec;
    const fs::file_status status = fs::symlink_status(path, ec);
    if (ec || status.type() != fs::file_type::regular) continue;
    const auto size = static_cast<std::size_t>(fs::file_size(path, ec));
    if (ec) continue;
    const std::size_t start = size > kMaxLogBytes ? size - kMaxLogBytes : 0;
    HttpResponse response;
    if (!readRange(path, start, size - start, response.body)) continue;
    response.contentType = "text/plain; charset=utf-8";
    response.headers.emplace_back("X-Content-Type-Options", "nosniff");
    if (start > 0) response.headers.emplace_back("X-Log-Truncated", "true");
    return response;
  }
  return errorResponse(404, "not_found", "job " + jobId + " has no worker log");
}

}  // namespace granular::server
