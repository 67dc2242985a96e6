#pragma once
/// Free space and full disks: how much room a directory's file system has left, whether an
/// error says the disk was full, and byte sizes as people write them ("256M", "1GiB").

#include <cstdint>
#include <exception>
#include <filesystem>
#include <optional>
#include <string>

namespace granular::server {

/// Bytes an unprivileged process may still write on the file system of `path` (statvfs:
/// f_bavail x f_frsize; a path not made yet: its nearest existing ancestor's); nullopt when it
/// cannot be asked.
std::optional<std::uint64_t> freeBytes(const std::filesystem::path& path);

/// True when `error` says the disk was full: a store write that found no room (SQLITE_FULL,
/// ENOSPC), a file write or a file-system call that failed with ENOSPC or EDQUOT.
bool isDiskFull(const std::exception& error);

/// A byte count: digits with an optional suffix k, M, G or T (powers of 1024; "KiB", "MB" and
/// the like mean the same), e.g. "0", "4096", "256M", "1.5G". Throws std::invalid_argument
/// naming the text.
std::uint64_t parseByteSize(const std::string& text);

/// `bytes` for people: "512 B", "3.0 MiB", "1.2 GiB".
std::string formatBytes(std::uint64_t bytes);

}  // namespace granular::server
