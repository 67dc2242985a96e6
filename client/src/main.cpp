/// granctl: the command-line client of granulard. Parses the command line with CLI11, then runs
/// one verb over HTTP. Exit codes: 0 success, 1 failure (also: not found), 2 usage or input error.

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <numeric>

#include "granular/client/ClientError.hpp"
#include "granular/client/Commands.hpp"
#include "granular/client/HttpClient.hpp"
#include "granular/client/ServerAddress.hpp"
#include "granular/client/Shell.hpp"

namespace {

using namespace granular::client;

#ifndef GRANULAR_VERSION
#define GRANULAR_VERSION "unknown"
#endif

constexpr const char* kVersionNumber = GRANULAR_VERSION;
constexpr const char* kVerbs =
    "submit, status, fetch, cancel, delete, logs, query, studies, jobs, version, completion, man";

/// granulard's default --data-dir, relative to the working directory like the daemon's.
constexpr const char* kDefaultDataDir = "granular-data";

/// The global options, shared by every verb.
struct GlobalOptions {
  std::string server;
  std::string tokenFile;
  std::string dataDir;
  std::string output;
  int timeoutSeconds = 120;
  double intervalSeconds = 1.0;
};

/// The first line of a token file (trimmed); `what` names it in errors.
std::string readTokenFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw usageError("cannot read " + what + " " + path);
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) throw usageError(what + " " + path + " is empty");
  return token;
}

/// The bearer token, from the first of: --token-file FILE (its first line), env GRANCTL_TOKEN,
/// DATA/token where DATA is --data-dir, else env GRANULAR_DATA_DIR, else granulard's default
/// (granular-data). None of them: no token (a daemon started with --no-auth).
std::string readToken(const GlobalOptions& options) {
  if (!options.tokenFile.empty()) return readTokenFile(options.tokenFile, "--token-file");
  if (const char* env = std::getenv("GRANCTL_TOKEN"); env != nullptr && *env != '\0') return env;
  std::string dataDir = options.dataDir;
  if (dataDir.empty()) {
    const char* env = std::getenv("GRANULAR_DATA_DIR");
    dataDir = env != nullptr && *env != '\0' ? env : kDefaultDataDir;
  }
  const std::string path = dataDir + "/token";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return "";
  return readTokenFile(path, "the daemon's token file");
}

/// Where a command line went astray: the deepest verb it names and the first word after it
/// that is neither a verb, a known flag nor a flag's value.
struct StrayWord {
  const CLI::App* app;
  std::string path;  ///< " fetch" for `granctl fetch result`
  std::string word;  ///< "result"; "" when every word was understood
};

StrayWord findStray(const CLI::App& root, int argc, char** argv) {
  StrayWord stray{&root, "", ""};
  auto findOption = [&](const std::string& flag) -> const CLI::Option* {
    for (const CLI::App* a : {stray.app, &root}) {
      for (const CLI::Option* o : a->get_options()) {
        if (o->nonpositional() && o->check_name(flag)) return o;
      }
    }
    return nullptr;
  };
  bool positionalTaken = false;
  for (int k = 1; k < argc; ++k) {
    const std::string token = argv[k];
    if (token.size() > 1 && token.front() == '-') {
      const std::string flag = token.substr(0, token.find('='));
      const CLI::Option* option = findOption(flag);
      if (option == nullptr) {
        if (stray.word.empty()) stray.word = token;
        continue;
      }
      if (option->get_items_expected_max() > 0 && token.find('=') == std::string::npos) ++k;
      continue;
    }
    const auto verbs = stray.app->get_subcommands([](const CLI::App*) { return true; });
    const auto verb = std::find_if(verbs.begin(), verbs.end(),
                                   [&](const CLI::App* v) { return v->get_name() == token; });
    if (verb != verbs.end() && !positionalTaken) {
      stray.app = *verb;
      stray.path += " " + token;
      continue;
    }
    if (!verbs.empty() && stray.word.empty()) stray.word = token;
    positionalTaken = true;
  }
  return stray;
}

/// Adds the example footer every verb's --help ends with.
CLI::App* withExample(CLI::App* app, const std::string& examples) {
  app->footer("\nExample:\n" + examples);
  return app;
}

int run(int argc, char** argv) {
  CLI::App app{
      "granctl: submit granular packing studies to granulard, watch them and fetch "
      "their results.",
      "granctl"};
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the verb
  app.set_version_flag("--version", std::string("granctl ") + kVersionNumber +
                                        " (granctl version shows the server's too)");
  app.footer(
      "\nExit codes: 0 success; 1 failure (a job failed, no such job or study, server error,\n"
      "server unreachable); 2 usage or input error (bad flag or file, unknown verb, ambiguous\n"
      "ID prefix, HTTP 4xx but 404 and 409).\n"
      "IDs: a full job or study id, or any unique prefix of one (the 12 characters progress "
      "shows).\n"
      "-o json prints the server's body (with a final newline); -o table is for people. Default:\n"
      "json for `fetch results`, table otherwise. Files are -O/--out, never -o. Progress\n"
      "(--wait, --watch: the same) goes to stdout with -o table and to stderr with -o json: bars\n"
      "on a terminal, plain lines otherwise; it rides out a daemon restart of up to a minute.\n"
      "\nExample:\n"
      "  granctl submit client/examples/quickstart-study.json --wait\n"
      "  granctl --server http://10.0.0.5:8470 jobs --state running");

  GlobalOptions global;
  const char* envServer = std::getenv("GRANCTL_SERVER");
  global.server = envServer != nullptr && *envServer != '\0' ? envServer : kDefaultServer;
  app.add_option("--server", global.server,
                 "granulard's URL http://HOST:PORT (env GRANCTL_SERVER; default " +
                     std::string(kDefaultServer) + ")");
  app.add_option("--token-file", global.tokenFile,
                 "file whose first line is the bearer token (else env GRANCTL_TOKEN, else "
                 "DATA/token of --data-dir)");
  app.add_option("--data-dir", global.dataDir,
                 "granulard's data directory, whose token file DATA/token is read when neither "
                 "--token-file nor GRANCTL_TOKEN is given (env GRANULAR_DATA_DIR; default " +
                     std::string(kDefaultDataDir) + ", granulard's)");
  app.add_option("-o,--output", global.output, "output: json (the server's bytes) or table")
      ->check(CLI::IsMember({"json", "table"}));
  app.add_option("--timeout", global.timeoutSeconds,
                 "seconds a network read or write may stall before failing (default 120)")
      ->check(CLI::Range(1, 86400));
  app.add_option("--interval", global.intervalSeconds,
                 "seconds between polls of --wait / --watch (default 1)")
      ->check(CLI::Range(0.05, 3600.0));

  std::function<int(Context&)> verb;

  // submit
  SubmitOptions submit;
  auto* submitApp =
      withExample(app.add_subcommand("submit", "submit a study spec (JSON); prints the study"),
                  "  granctl submit client/examples/quickstart-study.json --wait\n"
                  "  granctl submit study.json --dry-run            # validate, queue nothing\n"
                  "  cat study.json | granctl submit - -o json | jq -r .id");
  submitApp->add_option("FILE", submit.file, "study spec file, or - for stdin")->required();
  submitApp->add_flag("--wait,--watch", submit.wait,
                      "wait until every job has ended, with progress; exit 1 if any failed");
  submitApp->add_flag("--dry-run", submit.dryRun,
                      "validate the whole spec on the server and show its jobs; queue nothing");
  submitApp->callback([&] { verb = [&](Context& c) { return submitCommand(c, submit); }; });

  // status
  StatusOptions status;
  auto* statusApp = withExample(
      app.add_subcommand("status", "show a job or a study (by ID), or all unfinished jobs"),
      "  granctl status                 # queued and running jobs\n"
      "  granctl status STUDY_ID --watch");
  statusApp->add_option("ID", status.id, "job or study ID");
  statusApp->add_flag("--watch,--wait", status.watch,
                      "redraw progress until every job has ended; exit 1 if any failed");
  statusApp->callback([&] { verb = [&](Context& c) { return statusCommand(c, status); }; });

  // fetch
  auto* fetchApp = withExample(
      app.add_subcommand("fetch", "fetch results, contacts, particles, plots or a report"),
      "  granctl fetch results JOB_OR_STUDY_ID | jq .statistics.pfn\n"
      "  granctl fetch contacts JOB_ID -O contacts.csv");
  fetchApp->require_subcommand(1);

  FetchResultsOptions results;
  bool resultsStudy = false;
  bool resultsJob = false;
  auto* resultsApp =
      withExample(fetchApp->add_subcommand(
                      "results",
                      "a job's statistics (/v1/jobs/ID/results) or a study's aggregate over "
                      "seeds (/v1/studies/ID/results); the server tells which ID it is"),
                  "  granctl fetch results JOB_ID | jq .statistics.pfn.fit\n"
                  "  granctl fetch results STUDY_ID -o table");
  resultsApp->add_option("ID", results.id, "job or study ID")->required();
  auto* studyFlag = resultsApp->add_flag("--study", resultsStudy, "ID is a study");
  resultsApp->add_flag("--job", resultsJob, "ID is a job")->excludes(studyFlag);
  resultsApp->callback([&] {
    if (resultsStudy) results.kind = IdKind::Study;
    if (resultsJob) results.kind = IdKind::Job;
    verb = [&](Context& c) { return fetchResultsCommand(c, results); };
  });

  FetchTableOptions contacts;
  contacts.table = "contacts";
  auto* contactsApp = withExample(
      fetchApp->add_subcommand("contacts",
                               "a job's contacts (i,j,kind,fnx..ftz,cx..cz,overlap,...), streamed"),
      "  granctl fetch contacts JOB_ID -O contacts.csv\n"
      "  granctl fetch contacts JOB_ID --format json | jq '.contacts | length'\n"
      "  granctl fetch contacts JOB_ID --format lammps -O contacts.dump   # OVITO: dump local");
  contactsApp->add_option("ID", contacts.id, "job ID")->required();
  contactsApp
      ->add_option("--format", contacts.format,
                   "csv (default), json, or lammps (a LAMMPS dump local frame)")
      ->check(CLI::IsMember({"csv", "json", "lammps"}));
  contactsApp->add_option("-O,--out", contacts.outFile, "write to FILE (default stdout)");
  contactsApp->add_flag("--force", contacts.force, "overwrite FILE if it exists");
  contactsApp->callback([&] { verb = [&](Context& c) { return fetchTableCommand(c, contacts); }; });

  FetchTableOptions particles;
  particles.table = "particles";
  auto* particlesApp =
      withExample(fetchApp->add_subcommand(
                      "particles", "a job's particles (id,x,y,z,vx..wz,radius,frozen), streamed"),
                  "  granctl fetch particles JOB_ID -O particles.csv\n"
                  "  granctl fetch particles JOB_ID --format lammps -O particles.dump\n"
                  "  granctl fetch particles JOB_ID --format lammps-data -O packing.data   "
                  "# LAMMPS read_data");
  particlesApp->add_option("ID", particles.id, "job ID")->required();
  particlesApp
      ->add_option("--format", particles.format,
                   "csv (default), json, lammps (a LAMMPS dump custom frame) or lammps-data (a "
                   "LAMMPS data file, atom_style sphere)")
      ->check(CLI::IsMember({"csv", "json", "lammps", "lammps-data"}));
  particlesApp->add_option("-O,--out", particles.outFile, "write to FILE (default stdout)");
  particlesApp->add_flag("--force", particles.force, "overwrite FILE if it exists");
  particlesApp->callback(
      [&] { verb = [&](Context& c) { return fetchTableCommand(c, particles); }; });

  FetchPlotOptions plot;
  bool plotStudy = false;
  auto* plotApp = withExample(
      fetchApp->add_subcommand("plot", "an SVG plot of a job or a study; without NAME, list them"),
      "  granctl fetch plot JOB_ID                      # lists the plots\n"
      "  granctl fetch plot JOB_ID force_network -O force_network.svg");
  plotApp->add_option("ID", plot.id, "job or study ID")->required();
  plotApp->add_option("NAME", plot.name, "plot name: pfn, pft, force_network, ...");
  plotApp->add_option("-O,--out", plot.outFile,
                      "write to FILE.svg (default NAME.svg; - for stdout)");
  plotApp->add_flag("--force", plot.force, "overwrite the file if it exists");
  plotApp->add_flag("--study", plotStudy, "ID is a study");
  plotApp->callback([&] {
    if (plotStudy) plot.kind = IdKind::Study;
    verb = [&](Context& c) { return fetchPlotCommand(c, plot); };
  });

  FetchReportOptions report;
  auto* reportApp =
      withExample(fetchApp->add_subcommand(
                      "report", "a study's reproduction report of the paper (HTML; --json)"),
                  "  granctl fetch report STUDY_ID -O silbert2002.html\n"
                  "  granctl fetch report STUDY_ID --json -O - | jq '.claims[] | [.id, .verdict]'");
  reportApp->add_option("ID", report.id, "study ID")->required();
  reportApp->add_option("-O,--out", report.outFile,
                        "write to FILE (default report-ID.html; - for stdout)");
  reportApp->add_flag("--force", report.force, "overwrite the file if it exists");
  reportApp->add_flag("--json", report.json, "the report as JSON (report.json)");
  reportApp->callback([&] { verb = [&](Context& c) { return fetchReportCommand(c, report); }; });

  // cancel
  std::string cancelId;
  auto* cancelApp =
      withExample(app.add_subcommand("cancel", "cancel a job, or every unfinished job of a study"),
                  "  granctl cancel JOB_ID");
  cancelApp->add_option("ID", cancelId, "job or study ID")->required();
  cancelApp->callback([&] { verb = [&](Context& c) { return cancelCommand(c, cancelId); }; });

  // delete
  std::string deleteId;
  auto* deleteApp =
      withExample(app.add_subcommand(
                      "delete", "delete a study and its results; jobs another study uses are kept"),
                  "  granctl delete STUDY_ID");
  deleteApp->add_option("STUDY", deleteId, "study ID")->required();
  deleteApp->callback([&] { verb = [&](Context& c) { return deleteCommand(c, deleteId); }; });

  // logs
  std::string logsId;
  auto* logsApp = withExample(app.add_subcommand("logs", "print a job's worker log"),
                              "  granctl logs JOB_ID | tail");
  logsApp->add_option("JOB", logsId, "job ID")->required();
  logsApp->callback([&] { verb = [&](Context& c) { return logsCommand(c, logsId); }; });

  // version
  auto* versionApp =
      withExample(app.add_subcommand("version", "show granctl's version and the server's"),
                  "  granctl version\n  granctl --server http://10.0.0.5:8470 version -o json");
  versionApp->callback(
      [&] { verb = [&](Context& c) { return versionCommand(c, kVersionNumber); }; });

  // completion, man: written from this very command line, no server needed
  std::string shell;
  auto* completionApp =
      withExample(app.add_subcommand("completion", "print a shell completion script (bash or zsh)"),
                  "  source <(granctl completion bash)\n"
                  "  granctl completion zsh > \"${fpath[1]}/_granctl\"");
  completionApp->add_option("SHELL", shell, "bash or zsh")
      ->required()
      ->check(CLI::IsMember({"bash", "zsh"}));
  bool offline = false;
  completionApp->callback([&] { offline = true; });
  auto* manApp = withExample(app.add_subcommand("man", "print the manual page (roff)"),
                             "  granctl man | man -l -");
  manApp->callback([&] { offline = true; });

  // query
  std::vector<std::string> sqlWords;
  auto* queryApp = withExample(
      app.add_subcommand("query", "run a read-only SQL query on the store (time- and row-limited)"),
      "  granctl query \"SELECT state, count(*) FROM jobs GROUP BY state\"");
  queryApp->add_option("SQL", sqlWords, "the SELECT statement (words are joined by spaces)")
      ->required();
  queryApp->callback([&] {
    verb = [&](Context& c) {
      const std::string sql = std::accumulate(
          sqlWords.begin(), sqlWords.end(), std::string(),
          [](const std::string& a, const std::string& b) { return a.empty() ? b : a + " " + b; });
      return queryCommand(c, sql);
    };
  });

  // studies
  std::optional<int> studiesLimit;
  auto* studiesApp = withExample(app.add_subcommand("studies", "list studies, newest first"),
                                 "  granctl studies -o json | jq -r '.studies[].id'");
  studiesApp->add_option("--limit", studiesLimit, "at most N studies")->check(CLI::PositiveNumber);
  studiesApp->callback([&] { verb = [&](Context& c) { return studiesCommand(c, studiesLimit); }; });

  // jobs
  JobsOptions jobs;
  auto* jobsApp = withExample(app.add_subcommand("jobs", "list jobs, newest first"),
                              "  granctl jobs --state failed\n"
                              "  granctl jobs --study STUDY_ID -o json | jq '.jobs[].state'");
  jobsApp->add_option("--state", jobs.state, "queued, running, succeeded, failed or cancelled")
      ->check(CLI::IsMember({"queued", "running", "succeeded", "failed", "cancelled"}));
  jobsApp->add_option("--study", jobs.study, "only the jobs of this study");
  jobsApp->add_option("--limit", jobs.limit, "at most N jobs")->check(CLI::PositiveNumber);
  jobsApp->callback([&] { verb = [&](Context& c) { return jobsCommand(c, jobs); }; });

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const StrayWord stray = findStray(app, argc, argv);
    const std::string name = "granctl" + stray.path;
    const bool noVerb = dynamic_cast<const CLI::RequiredError*>(&e) != nullptr &&
                        std::string(e.what()).find("subcommand") != std::string::npos;
    const std::vector<std::string> verbs = subcommandNames(*stray.app);
    if (!verbs.empty() && !stray.word.empty() && stray.word.front() != '-') {
      std::string text = "granctl: unknown verb '" + stray.word + "' for " + name;
      const std::string suggestion = closestName(stray.word, verbs);
      if (!suggestion.empty()) text += "; did you mean '" + suggestion + "'?";
      text += " (" + joinNames(verbs) + "; " + name + " --help)";
      std::fprintf(stderr, "%s\n", text.c_str());
    } else if (!verbs.empty() && noVerb) {
      std::fprintf(stderr, "granctl: %s needs a verb (%s; %s --help)\n", name.c_str(),
                   joinNames(verbs).c_str(), name.c_str());
    } else {
      std::string text = std::string("granctl: ") + e.what();
      if (stray.word.rfind("--", 0) == 0) {
        const std::string flag = stray.word.substr(0, stray.word.find('='));
        const std::string suggestion = closestName(flag, optionNames(*stray.app, app));
        if (!suggestion.empty()) text += "; did you mean " + suggestion + "?";
      }
      std::fprintf(stderr, "%s (see %s --help)\n", text.c_str(), name.c_str());
    }
    return kExitUsage;
  }
  if (offline) {
    if (!shell.empty()) {
      std::fputs(completionScript(app, shell).c_str(), stdout);
    } else {
      std::fputs(manPage(app, kVersionNumber).c_str(), stdout);
    }
    return kExitSuccess;
  }
  if (!verb) {
    std::fprintf(stderr, "granctl: a verb is required (%s; granctl --help)\n", kVerbs);
    return kExitUsage;
  }

  const ServerAddress server = ServerAddress::parse(global.server);
  HttpTimeouts timeouts;
  timeouts.io = std::chrono::seconds(global.timeoutSeconds);
  HttpClient http(server, readToken(global), timeouts);
  Context context{http, std::nullopt,
                  std::chrono::milliseconds(static_cast<long>(global.intervalSeconds * 1000))};
  if (global.output == "json") context.requested = OutputMode::Json;
  if (global.output == "table") context.requested = OutputMode::Table;
  return verb(context);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const ClientError& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "granctl: %s\n", e.what());
    return e.exitCode();
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "granctl: internal error: %s\n", e.what());
    return kExitFailure;
  }
}
