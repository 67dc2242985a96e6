#pragma once
/// Numbers as text, appended to a string: doubles in their shortest round-trip form (read back,
/// the same double), integers in decimal. Non-finite doubles are left to the caller's format
/// (JSON null, CSV nan/inf).

#include <charconv>
#include <cstdint>
#include <string>

namespace granular::schema {

inline void appendShortest(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

inline void appendInteger(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace granular::schema
