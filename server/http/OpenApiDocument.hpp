#pragma once
/// The OpenAPI 3.1 description of granulard's HTTP API (server/http/openapi.json), embedded at
/// build time (cmake/EmbedText.cmake) and served at GET /v1/openapi.json.

#include <string_view>

namespace granular::server {

/// The bytes of server/http/openapi.json as they were when granulard was built.
std::string_view openApiDocument();

}  // namespace granular::server
