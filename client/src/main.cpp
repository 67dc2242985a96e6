/// granctl: the command-line client of granulard (DESIGN §5). Parses the command line with
/// CLI11, then runs one verb over HTTP. Exit codes: 0 success, 1 failure, 2 usage or input error.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <numeric>

#include "granular/client/ClientError.hpp"
#include "granular/client/Commands.hpp"
#include "granular/client/HttpClient.hpp"
#include "granular/client/ServerAddress.hpp"

namespace {

using namespace granular::client;

constexpr const char* kVersion = "granctl 0.2.0";
constexpr const char* kVerbs = "submit, status, fetch, cancel, query, studies, jobs";

/// The global options, shared by every verb.
struct GlobalOptions {
  std::string server;
  std::string tokenFile;
  std::string output;
  int timeoutSeconds = 120;
  double intervalSeconds = 1.0;
};

/// The bearer token: --token-file FILE (its first line) wins over GRANCTL_TOKEN.
std::string readToken(const GlobalOptions& options) {
  if (options.tokenFile.empty()) {
    const char* env = std::getenv("GRANCTL_TOKEN");
    return env != nullptr ? env : "";
  }
  std::ifstream in(options.tokenFile);
  if (!in) throw usageError("cannot read --token-file " + options.tokenFile);
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) throw usageError("--token-file " + options.tokenFile + " is empty");
  return token;
}

/// Adds the example footer every verb's --help ends with.
CLI::App* withExample(CLI::App* app, const std::string& examples) {
  app->footer("\nExample:\n" + examples);
  return app;
}

int run(int argc, char** argv) {
  CLI::App app{
      "granctl: submit granular packing studies to granulard, watch them and fetch "
      "their results (DESIGN §5).",
      "granctl"};
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the verb
  app.set_version_flag("--version", kVersion);
  app.footer(
      "\nExit codes: 0 success; 1 failure (a job failed, server error, server unreachable);\n"
      "2 usage or input error (bad flag or file, unknown verb or ID, HTTP 4xx but 409).\n"
      "-o json prints the server's body byte for byte; -o table is for people. Default: json\n"
      "for `fetch results`, table otherwise. Progress (--wait, --watch) goes to stdout with\n"
      "-o table and to stderr with -o json: bars on a terminal, plain lines otherwise.\n"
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
                 "file whose first line is the bearer token (else env GRANCTL_TOKEN)");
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
  auto* submitApp = withExample(
      app.add_subcommand("submit", "submit a study spec (JSON, DESIGN §5); prints the study"),
      "  granctl submit client/examples/quickstart-study.json --wait\n"
      "  cat study.json | granctl submit - -o json | jq -r .id");
  submitApp->add_option("FILE", submit.file, "study spec file, or - for stdin")->required();
  submitApp->add_flag("--wait", submit.wait,
                      "wait until every job has ended, with progress; exit 1 if any failed");
  submitApp->callback([&] { verb = [&](Context& c) { return submitCommand(c, submit); }; });

  // status
  StatusOptions status;
  auto* statusApp = withExample(
      app.add_subcommand("status", "show a job or a study (by ID), or all unfinished jobs"),
      "  granctl status                 # queued and running jobs\n"
      "  granctl status STUDY_ID --watch");
  statusApp->add_option("ID", status.id, "job or study ID");
  statusApp->add_flag("--watch", status.watch,
                      "redraw progress until every job has ended; exit 1 if any failed");
  statusApp->callback([&] { verb = [&](Context& c) { return statusCommand(c, status); }; });

  // fetch
  auto* fetchApp =
      withExample(app.add_subcommand("fetch", "fetch results, contacts, particles or plots"),
                  "  granctl fetch results JOB_OR_STUDY_ID | jq .statistics.pfn\n"
                  "  granctl fetch contacts JOB_ID -o contacts.csv");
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
      "  granctl fetch contacts JOB_ID -o contacts.csv\n"
      "  granctl fetch contacts JOB_ID --format json | jq '.contacts | length'\n"
      "  granctl fetch contacts JOB_ID --format lammps -o contacts.dump   # OVITO: dump local");
  contactsApp->add_option("ID", contacts.id, "job ID")->required();
  contactsApp->add_option("--format", contacts.format,
                          "csv (default), json, or lammps (a LAMMPS dump local frame)")
      ->check(CLI::IsMember({"csv", "json", "lammps"}));
  contactsApp->add_option("-o,--out", contacts.outFile, "write to FILE (default stdout)");
  contactsApp->callback([&] { verb = [&](Context& c) { return fetchTableCommand(c, contacts); }; });

  FetchTableOptions particles;
  particles.table = "particles";
  auto* particlesApp =
      withExample(fetchApp->add_subcommand(
                      "particles", "a job's particles (id,x,y,z,vx..wz,radius,frozen), streamed"),
                  "  granctl fetch particles JOB_ID -o particles.csv\n"
                  "  granctl fetch particles JOB_ID --format lammps -o particles.dump\n"
                  "  granctl fetch particles JOB_ID --format lammps-data -o packing.data   "
                  "# LAMMPS read_data");
  particlesApp->add_option("ID", particles.id, "job ID")->required();
  particlesApp
      ->add_option("--format", particles.format,
                   "csv (default), json, lammps (a LAMMPS dump custom frame) or lammps-data (a "
                   "LAMMPS data file, atom_style sphere)")
      ->check(CLI::IsMember({"csv", "json", "lammps", "lammps-data"}));
  particlesApp->add_option("-o,--out", particles.outFile, "write to FILE (default stdout)");
  particlesApp->callback(
      [&] { verb = [&](Context& c) { return fetchTableCommand(c, particles); }; });

  FetchPlotOptions plot;
  bool plotStudy = false;
  auto* plotApp = withExample(
      fetchApp->add_subcommand("plot", "an SVG plot of a job or a study; without NAME, list them"),
      "  granctl fetch plot JOB_ID                      # lists the plots\n"
      "  granctl fetch plot JOB_ID force_network -o force_network.svg");
  plotApp->add_option("ID", plot.id, "job or study ID")->required();
  plotApp->add_option("NAME", plot.name, "plot name: pfn, pft, force_network, ...");
  plotApp->add_option("-o,--out", plot.outFile,
                      "write to FILE.svg (default NAME.svg; - for stdout)");
  plotApp->add_flag("--study", plotStudy, "ID is a study");
  plotApp->callback([&] {
    if (plotStudy) plot.kind = IdKind::Study;
    verb = [&](Context& c) { return fetchPlotCommand(c, plot); };
  });

  // cancel
  std::string cancelId;
  auto* cancelApp =
      withExample(app.add_subcommand("cancel", "cancel a job, or every unfinished job of a study"),
                  "  granctl cancel JOB_ID");
  cancelApp->add_option("ID", cancelId, "job or study ID")->required();
  cancelApp->callback([&] { verb = [&](Context& c) { return cancelCommand(c, cancelId); }; });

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
  auto* jobsApp = withExample(app.add_subcommand("jobs", "list jobs"),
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
  } catch (const CLI::ExtrasError& e) {
    if (app.get_subcommands().empty()) {
      const auto extras = app.remaining();
      const std::string word = extras.empty() ? std::string("?") : extras.front();
      std::fprintf(stderr, "granctl: unknown verb '%s' (verbs: %s; granctl --help)\n", word.c_str(),
                   kVerbs);
    } else {
      std::fprintf(stderr, "granctl: %s (see granctl %s --help)\n", e.what(),
                   app.get_subcommands().front()->get_name().c_str());
    }
    return kExitUsage;
  } catch (const CLI::ParseError& e) {
    std::string where;
    for (const CLI::App* sub = &app; sub != nullptr;) {
      const auto subs = sub->get_subcommands();
      if (subs.empty()) break;
      sub = subs.front();
      where += " " + sub->get_name();
    }
    if (app.get_subcommands().empty()) {
      std::string word;
      for (const auto& extra : app.remaining()) {
        if (!extra.empty() && extra.front() != '-') {
          word = extra;
          break;
        }
      }
      if (!word.empty()) {
        std::fprintf(stderr, "granctl: unknown verb '%s' (verbs: %s; granctl --help)\n",
                     word.c_str(), kVerbs);
      } else if (std::string(e.what()).find("subcommand") != std::string::npos) {
        std::fprintf(stderr, "granctl: a verb is required (%s; granctl --help)\n", kVerbs);
      } else {
        std::fprintf(stderr, "granctl: %s (see granctl --help)\n", e.what());
      }
    } else {
      std::fprintf(stderr, "granctl: %s (see granctl%s --help)\n", e.what(), where.c_str());
    }
    return kExitUsage;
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
