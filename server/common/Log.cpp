#include "Log.hpp"

#include <cstdio>
#include <mutex>

namespace granular::server {

void logLine(const std::string& message) {
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "granulard: %s\n", message.c_str());
  std::fflush(stderr);
}

}  // namespace granular::server
