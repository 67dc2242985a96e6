#pragma once
/// The verbs of granctl, each a function from typed options to an exit code.
/// They speak only HTTP (through HttpClient); errors are thrown as ClientError.

#include <chrono>
#include <optional>
#include <string>

#include "granular/client/HttpClient.hpp"

namespace granular::client {

/// `-o json`: the server's body bytes exactly; `-o table`: text for people.
enum class OutputMode { Json, Table };

/// What every verb needs.
struct Context {
  HttpClient& http;
  std::optional<OutputMode> requested;  ///< from `-o`; unset: the verb's default
  std::chrono::milliseconds pollInterval{1000};

  /// The output mode: the one asked for, else `verbDefault`.
  OutputMode mode(OutputMode verbDefault) const { return requested.value_or(verbDefault); }
};

/// Whether an ID names a job or a study (both are hex hashes; the server tells them apart).
enum class IdKind { Job, Study };

/// Length of a full job or study id (hex digits).
inline constexpr std::size_t kFullIdLength = 16;

/// An id the server knows, with its kind.
struct ResolvedId {
  IdKind kind;
  std::string id;  ///< the full id
};

/// The job or study `id` names: a full id, or a unique prefix of one (`only`: of that kind).
/// Throws ClientError: not found (exit 1), or an ambiguous prefix listing the candidates (2).
ResolvedId resolveId(Context& ctx, const std::string& id, std::optional<IdKind> only);

/// `granctl submit FILE|- [--wait|--watch] [--dry-run]`.
struct SubmitOptions {
  std::string file;     ///< "-" for stdin
  bool wait = false;    ///< watch the study until every job has ended
  bool dryRun = false;  ///< validate and show the plan; store and queue nothing
};
int submitCommand(Context& ctx, const SubmitOptions& options);

/// `granctl status [ID] [--watch|--wait]`.
struct StatusOptions {
  std::string id;  ///< job or study (or a unique prefix); empty: all jobs
  bool watch = false;
};
int statusCommand(Context& ctx, const StatusOptions& options);

/// `granctl fetch results ID [--study|--job]`.
struct FetchResultsOptions {
  std::string id;
  std::optional<IdKind> kind;  ///< unset: ask the server which it is
};
int fetchResultsCommand(Context& ctx, const FetchResultsOptions& options);

/// `granctl fetch contacts|particles ID [--format csv|json|lammps|lammps-data] [-O FILE]`.
struct FetchTableOptions {
  std::string table;  ///< "contacts" or "particles"
  std::string id;
  std::string format = "csv";
  std::string outFile;  ///< empty or "-": stdout
  bool force = false;   ///< overwrite an existing file
};
int fetchTableCommand(Context& ctx, const FetchTableOptions& options);

/// `granctl fetch plot ID [NAME] [-O FILE.svg] [--force]`; without NAME, lists the plots.
struct FetchPlotOptions {
  std::string id;
  std::string name;
  std::string outFile;  ///< empty: NAME.svg; "-": stdout
  bool force = false;   ///< overwrite an existing file
  std::optional<IdKind> kind;
};
int fetchPlotCommand(Context& ctx, const FetchPlotOptions& options);

/// Options of `granctl fetch report STUDY_ID [-O FILE] [--force] [--json]`.
struct FetchReportOptions {
  std::string id;
  std::string outFile;  ///< empty: report-STUDY_ID.html (.json with json); "-": stdout
  bool force = false;   ///< overwrite an existing file
  bool json = false;    ///< the report as JSON (report.json) instead of the HTML page
};
/// `granctl fetch report`: a study's reproduction report of the paper (GET
/// /v1/studies/{id}/report or report.json), written to a file as `fetch plot` writes one.
int fetchReportCommand(Context& ctx, const FetchReportOptions& options);

/// `granctl cancel ID` (a job, or every unfinished job of a study).
int cancelCommand(Context& ctx, const std::string& id);

/// `granctl delete STUDY`: the study, and those of its jobs no other study uses.
int deleteCommand(Context& ctx, const std::string& id);
/// `granctl logs JOB`: the worker's log of a job.
int logsCommand(Context& ctx, const std::string& id);
/// `granctl version`: this client's version and the server's (GET /healthz).
int versionCommand(Context& ctx, const std::string& clientVersion);
/// `granctl query SQL`.
int queryCommand(Context& ctx, const std::string& sql);

/// `granctl studies [--limit N]`.
int studiesCommand(Context& ctx, std::optional<int> limit);

/// `granctl jobs [--state S] [--study ID] [--limit N]`.
struct JobsOptions {
  std::string state;
  std::string study;
  std::optional<int> limit;
};
int jobsCommand(Context& ctx, const JobsOptions& options);

}  // namespace granular::client
