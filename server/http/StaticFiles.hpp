#pragma once
/// The dashboard's static files and the workers' logs: plain files served read-only, by name,
/// with the checks that keep a request inside its directory.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "HttpTypes.hpp"

namespace granular::server {

/// Largest static file served (the dashboard's biggest asset is three.js, ~0.7 MB).
inline constexpr std::size_t kMaxStaticFileBytes = 16u << 20;
/// Largest piece of a worker log served: its last MiB.
inline constexpr std::size_t kMaxLogBytes = 1u << 20;

/// The Content-Type of a file name by its extension (html, js, mjs, css, svg, png, json, txt,
/// ico, map); "" for any other extension, which is not served.
std::string staticContentType(const std::string& name);

/// True for a name that may be looked up in a static directory: one path segment of
/// [A-Za-z0-9._-], not starting with '.', at most 128 characters.
bool isSafeStaticName(const std::string& name);

/// GET of the file `name` in `root`. 404 (JSON error) when the name is unsafe, its type
/// unknown, the file absent, not a regular file, larger than kMaxStaticFileBytes, or when its
/// canonical path (symlinks resolved) lies outside the canonical `root`. Sets Content-Type,
/// `X-Content-Type-Options: nosniff`, `Cache-Control: no-cache` and, for HTML, a
/// Content-Security-Policy that allows requests to this origin only.
HttpResponse serveStaticFile(const std::filesystem::path& root, const std::string& name);

/// The worker log of job `jobId` (already known to the store): `worker.log` (the worker's
/// stderr) in the first of `jobRoots` whose `<root>/<jobId>/worker.log` is a regular file (not
/// a symlink); text/plain, its last kMaxLogBytes (header `X-Log-Truncated: true` when cut).
/// 404 with a JSON error when there is none.
HttpResponse serveWorkerLog(const std::vector<std::filesystem::path>& jobRoots,
                            const std::string& jobId);

}  // namespace granular::server
