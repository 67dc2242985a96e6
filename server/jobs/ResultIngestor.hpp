#pragma once
/// Reads a finished worker's job directory (result.json, particles.csv, contacts.csv,
/// plots/*.svg) and stores it in one transaction.

#include <cstdint>
#include <filesystem>
#include <string>

#include "granular/schema/Store.hpp"

namespace granular::server {

/// What an ingest did. Errors are values: `ok` false and `error` a sentence.
struct IngestOutcome {
  bool ok = false;
  bool workerFailed = false;  ///< result.json says "failed": `error` holds its error object
  bool stale = false;         ///< the job was no longer running (cancelled); nothing stored
  /// The store refused the write (busy, disk full): the directory is fine, try again later.
  bool storeFailed = false;
  bool diskFull = false;  ///< the store or a file had no room left
  std::string error;      ///< a sentence, or the worker's error object as JSON
  std::int64_t particles = 0;
  std::int64_t contacts = 0;
  double seconds = 0.0;
};

/// Ingests `dir` as the result of job `jobId` (which must be running). Never throws.
IngestOutcome ingestJobDirectory(schema::Store& store, const std::string& jobId,
                                 const std::filesystem::path& dir);

}  // namespace granular::server
