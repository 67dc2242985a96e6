#include "DiskSpace.hpp"

#include <sys/statvfs.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "granular/schema/AtomicFile.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

std::optional<std::uint64_t> freeBytes(const std::filesystem::path& path) {
  // a directory not made yet lives on the file system of its nearest existing ancestor
  std::filesystem::path at = path;
  struct statvfs info {};
  while (::statvfs(at.c_str(), &info) != 0) {
    if (errno != ENOENT || !at.has_relative_path()) return std::nullopt;
    at = at.parent_path();
  }
  return static_cast<std::uint64_t>(info.f_bavail) * static_cast<std::uint64_t>(info.f_frsize);
}

bool isDiskFull(const std::exception& error) {
  if (const auto* store = dynamic_cast<const schema::StoreError*>(&error)) return store->diskFull();
  return schema::isNoSpaceError(error);
}

std::uint64_t parseByteSize(const std::string& text) {
  const auto bad = [&] {
    return std::invalid_argument("size " + text +
                                 " is not a byte count (digits with an optional k, M, G or T)");
  };
  std::size_t end = 0;
  while (end < text.size() &&
         (std::isdigit(static_cast<unsigned char>(text[end])) != 0 || text[end] == '.')) {
    ++end;
  }
  if (end == 0) throw bad();
  double number = 0.0;
  try {
    std::size_t used = 0;
    number = std::stod(text.substr(0, end), &used);
    if (used != end) throw bad();
  } catch (const std::logic_error&) {
    throw bad();
  }
  std::string suffix = text.substr(end);
  while (!suffix.empty() && suffix.front() == ' ') suffix.erase(0, 1);
  for (char& c : suffix) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  double scale = 1.0;
  if (!suffix.empty() && suffix != "b") {
    const std::string units = "kmgt";
    const auto power = units.find(suffix.front());
    const std::string rest = suffix.substr(1);
    if (power == std::string::npos || !(rest.empty() || rest == "b" || rest == "ib")) throw bad();
    scale = std::pow(1024.0, static_cast<double>(power + 1));
  }
  const double bytes = std::round(number * scale);
  if (!std::isfinite(bytes) || bytes > 9.0e18) throw bad();
  return static_cast<std::uint64_t>(bytes);
}

std::string formatBytes(std::uint64_t bytes) {
  if (bytes < 1024) return std::to_string(bytes) + " B";
  const char* units[] = {"KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes) / 1024.0;
  int unit = 0;
  while (value >= 1024.0 && unit < 3) {
    value /= 1024.0;
    ++unit;
  }
  char text[32];
  std::snprintf(text, sizeof text, "%.1f %s", value, units[unit]);
  return text;
}

}  // namespace granular::server
