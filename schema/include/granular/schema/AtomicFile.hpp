#pragma once
/// Files written whole or not at all, the one way every module of granular writes a file.
///
/// The bytes go to a new temporary file beside the target, created with O_EXCL | O_NOFOLLOW
/// under a random name (so nothing planted there is followed or reused), then fsync'd, closed
/// (the close checked), renamed over the target and the directory fsync'd. A reader sees the
/// old file or the new one, never a part; a failed write leaves the target untouched and no
/// temporary behind. Errors name the file and the system's reason ("No space left on device").

#include <sys/types.h>

#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace granular::schema {

/// A write that failed: the message names the path and strerror(errno); `error()` is errno.
class FileWriteError : public std::runtime_error {
 public:
  FileWriteError(const std::string& message, int error)
      : std::runtime_error(message), m_error(error) {}
  int error() const { return m_error; }
  /// True when the file system was full (ENOSPC or EDQUOT).
  bool diskFull() const;

 private:
  int m_error;
};

/// One file being written: `write` as often as needed, then `commit`. Destroyed without a
/// commit, it removes its temporary and leaves the target as it was.
class AtomicFile {
 public:
  /// Creates the temporary beside `path` with permissions `mode`. Throws FileWriteError.
  explicit AtomicFile(std::filesystem::path path, mode_t mode = 0644);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends `bytes` (all of them, or throws FileWriteError).
  void write(std::string_view bytes);
  /// fsync, close, rename over the target, fsync of the directory. Throws FileWriteError.
  void commit();

 private:
  [[noreturn]] void fail(const std::string& what, int error);
  std::filesystem::path m_path;
  std::filesystem::path m_temporary;
  int m_fd = -1;
};

/// True when `error` says the file system was full (ENOSPC or EDQUOT): a FileWriteError, or a
/// std::system_error (std::filesystem::filesystem_error among them) with either code.
bool isNoSpaceError(const std::exception& error);

/// The message of a disk-full error: `what` (strerror says "No space left on device"), with
/// "no space left on device: " in front unless it says so already, in any case.
std::string noSpaceMessage(const std::string& what);

/// Writes `bytes` to `path` atomically (AtomicFile). Throws FileWriteError.
void writeFileAtomically(const std::filesystem::path& path, std::string_view bytes,
                         mode_t mode = 0644);

}  // namespace granular::schema
