#pragma once
/// The one JSON text writer of the project (Boost.JSON values to text). Numbers are written by
/// schema/NumberText (shortest round trip, "0.64" rather than Boost.JSON's "6.4E-1"),
/// non-finite doubles as null, strings escaped as JSON requires.

#include <boost/json/value.hpp>
#include <string>

namespace granular::schema {

/// Canonical JSON text: object keys sorted (byte order), no spaces, shortest numbers. Equal
/// values give equal text, so it is what identities (of jobs, studies, sweeps) hash.
std::string canonicalText(const boost::json::value& value);

/// The same writer in the value's own key order (responses, files meant to be read).
std::string jsonText(const boost::json::value& value);

}  // namespace granular::schema
