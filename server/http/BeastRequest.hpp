#pragma once
/// The one conversion of a parsed Beast request into the router's HttpRequest, used by the
/// server and by the HTTP fuzz target (so that the fuzzer drives exactly the server's path).

#include <boost/beast/http.hpp>

#include "HttpTypes.hpp"

namespace granular::server {

/// Method, origin-form path, decoded query parameters, body and Authorization header of `in`;
/// false (and `out` unspecified) when the target is not in origin form.
bool toRequest(const boost::beast::http::request<boost::beast::http::string_body>& in,
               HttpRequest& out);

}  // namespace granular::server
