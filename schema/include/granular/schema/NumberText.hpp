#pragma once
/// Numbers as text, the one formatter of the project: doubles in their shortest round-trip form
/// (read back, the same double: "0.64", "2e+05", "1e-08", as std::to_chars writes them),
/// integers in decimal. Non-finite doubles are left to the caller's format (JSON null, CSV
/// nan/inf). Used by the canonical JSON of a job (its identity), the CSV tables, the LAMMPS
/// text formats and decks, and error messages.

#include <charconv>
#include <cstdint>
#include <string>

namespace granular::schema {

/// Appends `v` in its shortest round-trip decimal form.
inline void appendShortest(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

/// Appends `v` in decimal.
inline void appendInteger(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

/// `v` in its shortest round-trip decimal form ("0.64", "200000" is "2e+05", "1e-08").
inline std::string formatNumber(double v) {
  std::string out;
  appendShortest(out, v);
  return out;
}

}  // namespace granular::schema
