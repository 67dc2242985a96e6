#pragma once
/// One-line diagnostics of the daemon on stderr (stdout carries only the `listening on` line).

#include <string>

namespace granular::server {

/// Writes "granulard: <message>" and a newline to stderr, whole lines even across threads.
void logLine(const std::string& message);

}  // namespace granular::server
