#include "granular/client/Commands.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "granular/client/ClientError.hpp"
#include "granular/client/ProgressView.hpp"
#include "granular/client/TextTable.hpp"

namespace granular::client {

namespace json = boost::json;

namespace {

/// Longest server message quoted on granctl's one error line.
constexpr std::size_t kMaxMessage = 400;

// ---------------------------------------------------------------------------------------------
// small JSON accessors (absent or mistyped fields read as empty)

const json::object* objectAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  return v != nullptr && v->is_object() ? &v->get_object() : nullptr;
}

const json::array* arrayAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  return v != nullptr && v->is_array() ? &v->get_array() : nullptr;
}

std::string stringAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  return v != nullptr && v->is_string() ? std::string(v->get_string()) : std::string();
}

std::optional<double> numberAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr || !v->is_number()) return std::nullopt;
  return v->to_number<double>();
}

std::int64_t integerAt(const json::object& o, std::string_view key) {
  const auto v = numberAt(o, key);
  return v ? static_cast<std::int64_t>(std::llround(*v)) : 0;
}

/// A value as a table cell: strings bare, null as "-", the rest as compact JSON.
std::string cell(const json::value& v) {
  if (v.is_string()) return std::string(v.get_string());
  if (v.is_null()) return "-";
  if (v.is_double()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v.get_double());
    return buf;
  }
  return json::serialize(v);
}

std::string cellAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  return v == nullptr ? "-" : cell(*v);
}

/// {"mean": m, "stderr": s} → "m ± s"; a plain value as a cell.
std::string meanCell(const json::value* v) {
  if (v == nullptr) return "-";
  if (v->is_object()) {
    const auto& o = v->get_object();
    const auto mean = numberAt(o, "mean");
    if (!mean) return cellAt(o, "mean");
    char buf[64];
    const auto error = numberAt(o, "stderr");
    if (error) {
      std::snprintf(buf, sizeof buf, "%.4g ± %.2g", *mean, *error);
    } else {
      std::snprintf(buf, sizeof buf, "%.4g", *mean);
    }
    return buf;
  }
  return cell(*v);
}

/// Seconds since the epoch as local "YYYY-MM-DD HH:MM:SS".
std::string timeCell(const json::object& o, std::string_view key) {
  const auto t = numberAt(o, key);
  if (!t) return "-";
  const std::time_t seconds = static_cast<std::time_t>(*t);
  std::tm local{};
  localtime_r(&seconds, &local);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &local);
  return buf;
}

/// "key=value key=value" of a flat object (a sweep point, or chosen params).
std::string labelOf(const json::object* o, const std::vector<std::string>& keys = {}) {
  if (o == nullptr) return {};
  std::string label;
  auto add = [&label](std::string_view k, const json::value& v) {
    if (!label.empty()) label += ' ';
    label += std::string(k) + "=" + cell(v);
  };
  if (keys.empty()) {
    for (const auto& [k, v] : *o) add(k, v);
  } else {
    for (const auto& k : keys) {
      if (const json::value* v = o->if_contains(k)) add(k, *v);
    }
  }
  return label;
}

/// The last non-empty line of a (possibly multi-line) message, cut to a sane length.
std::string lastLine(const std::string& text) {
  std::string line;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (l.find_first_not_of(" \t\r") != std::string::npos) line = l;
  }
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  if (line.size() > kMaxMessage) line = line.substr(0, kMaxMessage) + "...";
  return line;
}

/// "code: last line of message" of a job's error object.
std::string jobErrorLine(const json::object& job) {
  const json::value* e = job.if_contains("error");
  if (e == nullptr || e->is_null()) return {};
  if (e->is_string()) return lastLine(std::string(e->get_string()));
  if (!e->is_object()) return cell(*e);
  const std::string code = stringAt(e->get_object(), "code");
  const std::string message = lastLine(stringAt(e->get_object(), "message"));
  if (code.empty()) return message;
  return message.empty() ? code : code + ": " + message;
}

// ---------------------------------------------------------------------------------------------
// responses

/// The ClientError for a non-2xx response: 4xx is the caller's input (2), except 409 (the job is
/// not in a state that allows it: a failure, 1); 5xx and anything else is a failure (1).
[[noreturn]] void throwHttpError(const HttpResult& r, const std::string& action) {
  std::string code;
  std::string message;
  std::string field;
  boost::system::error_code ec;
  const json::value body = json::parse(r.body, ec);
  if (!ec && body.is_object()) {
    if (const json::object* e = objectAt(body.get_object(), "error")) {
      code = stringAt(*e, "code");
      message = lastLine(stringAt(*e, "message"));
      field = stringAt(*e, "field");
    }
    if (const json::object* jobError = objectAt(body.get_object(), "job_error")) {
      message += " (" + jobErrorLine(json::object{{"error", *jobError}}) + ")";
    }
  }
  if (message.empty()) message = lastLine(r.body);
  if (message.empty()) message = "no message";
  std::string detail = "HTTP " + std::to_string(r.status);
  if (!code.empty()) detail += " " + code;
  if (!field.empty()) detail += ", field " + field;
  std::string text = action + ": " + message + " (" + detail + ")";
  if (r.status == 401) text += "; set GRANCTL_TOKEN or --token-file";
  const bool input = r.status >= 400 && r.status < 500 && r.status != 409;
  throw ClientError(input ? kExitUsage : kExitFailure, text);
}

HttpResult expectOk(HttpResult r, const std::string& action) {
  if (!r.ok()) throwHttpError(r, action);
  return r;
}

json::value parseJson(const HttpResult& r, const std::string& action) {
  boost::system::error_code ec;
  json::value v = json::parse(r.body, ec);
  if (ec) throw failure(action + ": the server sent a body that is not JSON: " + ec.message());
  return v;
}

json::object parseObject(const HttpResult& r, const std::string& action) {
  json::value v = parseJson(r, action);
  if (!v.is_object()) throw failure(action + ": the server sent JSON that is not an object");
  return std::move(v.get_object());
}

/// `-o json`: the body's bytes exactly (a newline is added only on a terminal).
void printBody(const std::string& body) {
  std::fwrite(body.data(), 1, body.size(), stdout);
  if (isTerminal(stdout) && (body.empty() || body.back() != '\n')) std::fputc('\n', stdout);
  std::fflush(stdout);
}

std::string pathSegment(const std::string& id) { return percentEncode(id); }

void requireId(const std::string& id) {
  if (id.empty()) throw usageError("an ID is required");
}

/// Asks the server whether `id` is a job or a study.
IdKind resolveKind(Context& ctx, const std::string& id, std::optional<IdKind> forced) {
  requireId(id);
  if (forced) return *forced;
  const HttpResult job = ctx.http.get("/v1/jobs/" + pathSegment(id));
  if (job.ok()) return IdKind::Job;
  if (job.status != 404) throwHttpError(job, "job " + id);
  const HttpResult study = ctx.http.get("/v1/studies/" + pathSegment(id));
  if (study.ok()) return IdKind::Study;
  if (study.status != 404) throwHttpError(study, "study " + id);
  throw usageError("no job or study " + id + " on " + ctx.http.server().url +
                   " (granctl jobs / granctl studies list them)");
}

// ---------------------------------------------------------------------------------------------
// progress

/// Where progress goes: stdout when it is the output (-o table), stderr when stdout carries JSON.
std::FILE* progressStream(OutputMode mode) { return mode == OutputMode::Json ? stderr : stdout; }

JobProgress progressOf(const json::object& job, const std::string& label) {
  JobProgress p;
  p.id = stringAt(job, "id");
  p.label = label;
  p.state = stringAt(job, "state");
  if (const json::object* progress = objectAt(job, "progress")) {
    p.fraction = numberAt(*progress, "fraction").value_or(0.0);
    p.step = integerAt(*progress, "step");
    p.stepsMax = integerAt(*progress, "steps_max");
    p.particleStepsPerSecond = numberAt(*progress, "particle_steps_per_s");
  } else if (const auto fraction = numberAt(job, "progress")) {
    p.fraction = *fraction;
  }
  if (const json::object* params = objectAt(job, "params")) p.particles = integerAt(*params, "n");
  p.wallSeconds = numberAt(job, "wall_s");
  p.error = jobErrorLine(job);
  return p;
}

/// "2 running, 1 queued, 3 succeeded".
std::string countsText(const std::vector<JobProgress>& jobs) {
  std::map<std::string, int> counts;
  for (const auto& j : jobs) ++counts[j.state];
  std::string text;
  for (const char* s : {"running", "queued", "succeeded", "failed", "cancelled"}) {
    if (counts[s] == 0) continue;
    if (!text.empty()) text += ", ";
    text += std::to_string(counts[s]) + " " + s;
  }
  return text.empty() ? "no jobs" : text;
}

/// One line for a job's params: the fields that usually differ.
std::string paramsLabel(const json::object& job) {
  return labelOf(objectAt(job, "params"), {"scene", "n", "law", "mu", "seed"});
}

/// The outcome of watching: the last body seen and the jobs' last states.
struct WatchOutcome {
  std::string body;
  std::vector<JobProgress> jobs;
};

void sleepFor(const Context& ctx) { std::this_thread::sleep_for(ctx.pollInterval); }

WatchOutcome watchStudy(Context& ctx, const std::string& id, ProgressView& view) {
  const std::string action = "study " + id;
  for (;;) {
    HttpResult studyResponse = expectOk(ctx.http.get("/v1/studies/" + pathSegment(id)), action);
    const json::object study = parseObject(studyResponse, action);
    const json::object jobsBody = parseObject(
        expectOk(ctx.http.get("/v1/jobs?limit=10000&study=" + percentEncode(id)), action), action);
    std::map<std::string, const json::object*> byId;
    if (const json::array* jobs = arrayAt(jobsBody, "jobs")) {
      for (const auto& j : *jobs) {
        if (j.is_object()) byId[stringAt(j.get_object(), "id")] = &j.get_object();
      }
    }
    std::vector<JobProgress> list;
    if (const json::array* members = arrayAt(study, "jobs")) {
      for (const auto& m : *members) {
        if (!m.is_object()) continue;
        const json::object& member = m.get_object();
        const std::string jobId = stringAt(member, "id");
        const std::string label = labelOf(objectAt(member, "sweep"));
        const auto it = byId.find(jobId);
        list.push_back(progressOf(it != byId.end() ? *it->second : member, label));
      }
    }
    std::string name = stringAt(study, "name");
    const std::string headline =
        "study " + (name.empty() ? id : name + " " + id) + ": " + countsText(list);
    view.update(headline, list);
    const bool pending =
        std::any_of(list.begin(), list.end(), [](const JobProgress& j) { return j.pending(); });
    if (!pending) return {std::move(studyResponse.body), std::move(list)};
    sleepFor(ctx);
  }
}

WatchOutcome watchJob(Context& ctx, const std::string& id, ProgressView& view) {
  const std::string action = "job " + id;
  for (;;) {
    HttpResult response = expectOk(ctx.http.get("/v1/jobs/" + pathSegment(id)), action);
    const json::object job = parseObject(response, action);
    std::vector<JobProgress> list{progressOf(job, paramsLabel(job))};
    view.update("job " + id + ": " + list.front().state, list);
    if (!list.front().pending()) return {std::move(response.body), std::move(list)};
    sleepFor(ctx);
  }
}

/// Watches every job that is queued or running now (and any that start while watching).
WatchOutcome watchAll(Context& ctx, ProgressView& view) {
  std::set<std::string> tracked;
  for (;;) {
    HttpResult response = expectOk(ctx.http.get("/v1/jobs?limit=10000"), "jobs");
    const json::object body = parseObject(response, "jobs");
    std::vector<JobProgress> list;
    if (const json::array* jobs = arrayAt(body, "jobs")) {
      for (const auto& j : *jobs) {
        if (!j.is_object()) continue;
        JobProgress p = progressOf(j.get_object(), paramsLabel(j.get_object()));
        if (p.pending()) tracked.insert(p.id);
        if (tracked.contains(p.id)) list.push_back(std::move(p));
      }
    }
    if (tracked.empty()) return {std::move(response.body), {}};
    view.update("all jobs on " + ctx.http.server().url + ": " + countsText(list), list);
    const bool pending =
        std::any_of(list.begin(), list.end(), [](const JobProgress& j) { return j.pending(); });
    if (!pending) return {std::move(response.body), std::move(list)};
    sleepFor(ctx);
  }
}

/// 0 when every job succeeded; otherwise one line on stderr and 1.
int outcomeExitCode(const std::vector<JobProgress>& jobs) {
  int failed = 0;
  int cancelled = 0;
  const JobProgress* first = nullptr;
  for (const auto& j : jobs) {
    if (j.state == "failed") {
      ++failed;
      if (first == nullptr) first = &j;
    }
    if (j.state == "cancelled") ++cancelled;
  }
  if (failed == 0 && cancelled == 0) return kExitSuccess;
  std::string line = "granctl: ";
  if (failed > 0) {
    line += std::to_string(failed) + " of " + std::to_string(jobs.size()) + " jobs failed";
    if (cancelled > 0) line += ", " + std::to_string(cancelled) + " cancelled";
    line +=
        " (job " + first->id + ": " + (first->error.empty() ? "no diagnostic" : first->error) + ")";
  } else {
    line +=
        std::to_string(cancelled) + " of " + std::to_string(jobs.size()) + " jobs were cancelled";
  }
  std::fprintf(stderr, "%s\n", line.c_str());
  return kExitFailure;
}

// ---------------------------------------------------------------------------------------------
// tables

void printStudyTable(const json::object& study) {
  std::printf("study   %s  %s\n", stringAt(study, "id").c_str(), stringAt(study, "name").c_str());
  std::printf("state   %s\n", stringAt(study, "state").c_str());
  std::printf("created %s\n", timeCell(study, "created_at").c_str());
  if (const json::object* counts = objectAt(study, "counts")) {
    std::string text;
    for (const auto& [k, v] : *counts) {
      if (!text.empty()) text += "  ";
      text += std::string(k) + " " + cell(v);
    }
    std::printf("jobs    %s\n", text.c_str());
  }
  TextTable table({"JOB", "SWEEP", "STATE", "PROGRESS"});
  if (const json::array* jobs = arrayAt(study, "jobs")) {
    for (const auto& j : *jobs) {
      if (!j.is_object()) continue;
      const json::object& o = j.get_object();
      char progress[16];
      std::snprintf(progress, sizeof progress, "%.1f%%",
                    100.0 * numberAt(o, "progress").value_or(0));
      table.addRow(
          {stringAt(o, "id"), labelOf(objectAt(o, "sweep")), stringAt(o, "state"), progress});
    }
  }
  std::printf("\n");
  table.print(stdout);
}

void printJobTable(const json::object& job) {
  const JobProgress p = progressOf(job, "");
  std::printf("job      %s\n", p.id.c_str());
  std::printf("state    %s\n", p.state.c_str());
  if (p.state == "running" || p.state == "queued") {
    char fraction[64];
    std::snprintf(fraction, sizeof fraction, "%.1f%%  step %lld/%lld", 100.0 * p.fraction,
                  static_cast<long long>(p.step), static_cast<long long>(p.stepsMax));
    std::string text = fraction;
    if (p.particleStepsPerSecond) {
      text += "  " + formatRate(*p.particleStepsPerSecond) + " particle-steps/s";
    }
    std::printf("progress %s\n", text.c_str());
  }
  std::printf("params   %s\n", labelOf(objectAt(job, "params")).c_str());
  std::printf("created  %s\n", timeCell(job, "created_at").c_str());
  std::printf("started  %s\n", timeCell(job, "started_at").c_str());
  std::printf("finished %s\n", timeCell(job, "finished_at").c_str());
  if (p.wallSeconds) std::printf("wall     %s\n", formatDuration(*p.wallSeconds).c_str());
  if (const json::array* studies = arrayAt(job, "studies")) {
    std::string text;
    for (const auto& s : *studies) text += (text.empty() ? "" : " ") + cell(s);
    std::printf("studies  %s\n", text.empty() ? "-" : text.c_str());
  }
  if (!p.error.empty()) std::printf("error    %s\n", p.error.c_str());
}

void printJobsTable(const json::object& body, bool pendingOnly) {
  TextTable table({"JOB", "STATE", "PROGRESS", "SCENE", "N", "LAW", "MU", "SEED", "WALL"});
  std::vector<JobProgress> all;
  if (const json::array* jobs = arrayAt(body, "jobs")) {
    for (const auto& j : *jobs) {
      if (!j.is_object()) continue;
      const json::object& o = j.get_object();
      const JobProgress p = progressOf(o, "");
      all.push_back(p);
      if (pendingOnly && !p.pending()) continue;
      const json::object empty;
      const json::object* params = objectAt(o, "params");
      const json::object& pr = params != nullptr ? *params : empty;
      char progress[16];
      std::snprintf(progress, sizeof progress, "%.1f%%",
                    100.0 * (p.state == "succeeded" ? 1.0 : p.fraction));
      table.addRow({p.id, p.state, progress, cellAt(pr, "scene"), cellAt(pr, "n"),
                    cellAt(pr, "law"), cellAt(pr, "mu"), cellAt(pr, "seed"),
                    p.wallSeconds ? formatDuration(*p.wallSeconds) : "-"});
    }
  }
  if (pendingOnly) std::printf("%s\n", countsText(all).c_str());
  if (table.size() > 0) {
    if (pendingOnly) std::printf("\n");
    table.print(stdout);
  } else if (!pendingOnly) {
    std::printf("no jobs\n");
  }
}

void printFit(const char* name, const json::object& stats) {
  const json::object* block = objectAt(stats, name);
  if (block == nullptr) return;
  const json::object* fit = objectAt(*block, "fit");
  if (fit == nullptr) return;
  std::printf("  %-12s a=%s  b=%s  beta=%s\n", name, meanCell(fit->if_contains("a")).c_str(),
              meanCell(fit->if_contains("b")).c_str(), meanCell(fit->if_contains("beta")).c_str());
}

void printJobResultsTable(const json::object& results) {
  std::printf("job    %s  (%s)\n", stringAt(results, "job").c_str(),
              stringAt(results, "state").c_str());
  std::printf("params %s\n", labelOf(objectAt(results, "params")).c_str());
  if (const json::object* packing = objectAt(results, "packing")) {
    std::printf("packing\n");
    for (const auto& [k, v] : *packing)
      std::printf("  %-20s %s\n", std::string(k).c_str(), cell(v).c_str());
  }
  if (const json::object* run = objectAt(results, "run")) {
    std::printf("run\n");
    for (const auto& [k, v] : *run)
      std::printf("  %-20s %s\n", std::string(k).c_str(), cell(v).c_str());
  }
  if (const json::object* stats = objectAt(results, "statistics")) {
    std::printf("fits P(f) = a (1 - b exp(-f^2)) exp(-beta f)\n");
    for (const char* name : {"pfn", "pfn_partial", "pft", "pfn_base", "pfn_wall"}) {
      printFit(name, *stats);
    }
    std::string names;
    for (const auto& [k, v] : *stats) names += (names.empty() ? "" : " ") + std::string(k);
    std::printf("statistics %s\n", names.c_str());
  }
}

void printStudyResultsTable(const json::object& results) {
  std::printf("study %s  %s  (aggregated over %s)\n", stringAt(results, "study").c_str(),
              stringAt(results, "name").c_str(), stringAt(results, "aggregated_over").c_str());
  TextTable table(
      {"PARAMS", "SAMPLES", "PHI_BULK", "Z_MEAN", "Z_NO_RATTLERS", "COULOMB", "PFN_BETA"});
  if (const json::array* groups = arrayAt(results, "groups")) {
    for (const auto& g : *groups) {
      if (!g.is_object()) continue;
      const json::object& o = g.get_object();
      const json::object empty;
      const json::object* packing = objectAt(o, "packing");
      const json::object& pk = packing != nullptr ? *packing : empty;
      std::string beta = "-";
      if (const json::object* stats = objectAt(o, "statistics")) {
        if (const json::object* pfn = objectAt(*stats, "pfn")) {
          if (const json::object* fit = objectAt(*pfn, "fit"))
            beta = meanCell(fit->if_contains("beta"));
        }
      }
      table.addRow({labelOf(objectAt(o, "params")), cellAt(o, "samples"),
                    meanCell(pk.if_contains("phi_bulk")), meanCell(pk.if_contains("z_mean")),
                    meanCell(pk.if_contains("z_mean_no_rattlers")),
                    meanCell(pk.if_contains("coulomb_fraction")), beta});
    }
  }
  table.print(stdout);
}

// ---------------------------------------------------------------------------------------------
// files

std::string readSpec(const std::string& file) {
  std::string text;
  if (file == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
    if (std::cin.bad()) throw usageError("cannot read the study spec from stdin");
  } else {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw usageError("cannot read " + file + ": " + std::strerror(errno));
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) throw usageError("cannot read " + file + ": " + std::strerror(errno));
  }
  const std::string name = file == "-" ? "stdin" : file;
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw usageError(name + " is empty (expected a study spec, DESIGN §5)");
  }
  json::stream_parser parser;
  boost::system::error_code ec;
  const std::size_t consumed = parser.write(text.data(), text.size(), ec);
  if (!ec) parser.finish(ec);
  if (ec) {
    std::size_t line = 1;
    std::size_t column = 1;
    for (std::size_t k = 0; k < std::min(consumed, text.size()); ++k) {
      if (text[k] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    throw usageError(name + ":" + std::to_string(line) + ":" + std::to_string(column) +
                     ": not valid JSON: " + ec.message());
  }
  if (!parser.release().is_object()) {
    throw usageError(name + " is not a JSON object (expected a study spec, DESIGN §5)");
  }
  return text;
}

/// A file written as the body arrives; removed again unless `commit` is called.
class OutputFile {
 public:
  explicit OutputFile(const std::string& path) : m_path(path) {
    if (path.empty() || path == "-") {
      m_file = stdout;
      return;
    }
    m_file = std::fopen(path.c_str(), "wb");
    if (m_file == nullptr) throw usageError("cannot write " + path + ": " + std::strerror(errno));
    m_owned = true;
  }
  ~OutputFile() {
    if (!m_owned) return;
    std::fclose(m_file);
    if (!m_committed) std::remove(m_path.c_str());
  }
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  void write(std::string_view piece) {
    if (std::fwrite(piece.data(), 1, piece.size(), m_file) != piece.size()) {
      throw failure("cannot write " + describe() + ": " + std::strerror(errno));
    }
    m_bytes += piece.size();
  }
  void commit() {
    if (std::fflush(m_file) != 0)
      throw failure("cannot write " + describe() + ": " + std::strerror(errno));
    m_committed = true;
  }
  bool toStdout() const { return !m_owned; }
  std::size_t bytes() const { return m_bytes; }

 private:
  std::string describe() const { return m_owned ? m_path : "stdout"; }
  std::string m_path;
  std::FILE* m_file = nullptr;
  bool m_owned = false;
  bool m_committed = false;
  std::size_t m_bytes = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// verbs

int submitCommand(Context& ctx, const SubmitOptions& options) {
  const OutputMode mode = ctx.mode(OutputMode::Table);
  const std::string spec = readSpec(options.file);
  const std::string action =
      "submit " + (options.file == "-" ? std::string("stdin") : options.file);
  const HttpResult response = expectOk(ctx.http.post("/v1/studies", spec), action);
  const json::object study = parseObject(response, action);
  const std::string id = stringAt(study, "id");
  if (id.empty()) throw failure(action + ": the server's answer has no study id");

  if (!options.wait) {
    if (mode == OutputMode::Json) {
      printBody(response.body);
    } else {
      std::printf("submitted study %s  %s: %s new, %s reused, %s requeued jobs\n", id.c_str(),
                  stringAt(study, "name").c_str(), cellAt(study, "new_jobs").c_str(),
                  cellAt(study, "reused_jobs").c_str(), cellAt(study, "requeued_jobs").c_str());
      printStudyTable(study);
      std::printf("\nwatch it: granctl status %s --watch\n", id.c_str());
    }
    return kExitSuccess;
  }

  std::FILE* progress = progressStream(mode);
  std::fprintf(progress,
               "submitted study %s (%s new, %s reused jobs); waiting (Ctrl-C stops waiting, "
               "not the jobs)\n",
               id.c_str(), cellAt(study, "new_jobs").c_str(), cellAt(study, "reused_jobs").c_str());
  ProgressView view(progress, isTerminal(progress));
  const WatchOutcome outcome = watchStudy(ctx, id, view);
  if (mode == OutputMode::Json) {
    printBody(outcome.body);
  } else {
    std::printf("\nstudy %s: %s\n", id.c_str(), countsText(outcome.jobs).c_str());
    const bool anySucceeded =
        std::any_of(outcome.jobs.begin(), outcome.jobs.end(),
                    [](const JobProgress& j) { return j.state == "succeeded"; });
    if (anySucceeded) {
      std::printf("results: granctl fetch results %s\n", id.c_str());
      std::printf(
          "plots:   granctl fetch plot JOB_ID   (lists them; JOB_ID from granctl status %s)\n",
          id.c_str());
    }
  }
  return outcomeExitCode(outcome.jobs);
}

int statusCommand(Context& ctx, const StatusOptions& options) {
  const OutputMode mode = ctx.mode(OutputMode::Table);
  std::FILE* progress = progressStream(mode);
  if (options.id.empty()) {
    if (options.watch) {
      ProgressView view(progress, isTerminal(progress));
      const WatchOutcome outcome = watchAll(ctx, view);
      if (outcome.jobs.empty()) std::fprintf(progress, "no queued or running jobs\n");
      if (mode == OutputMode::Json) printBody(outcome.body);
      return outcomeExitCode(outcome.jobs);
    }
    const HttpResult response = expectOk(ctx.http.get("/v1/jobs?limit=10000"), "jobs");
    if (mode == OutputMode::Json) {
      printBody(response.body);
    } else {
      printJobsTable(parseObject(response, "jobs"), true);
    }
    return kExitSuccess;
  }

  const IdKind kind = resolveKind(ctx, options.id, std::nullopt);
  if (options.watch) {
    ProgressView view(progress, isTerminal(progress));
    const WatchOutcome outcome =
        kind == IdKind::Study ? watchStudy(ctx, options.id, view) : watchJob(ctx, options.id, view);
    if (mode == OutputMode::Json) printBody(outcome.body);
    return outcomeExitCode(outcome.jobs);
  }
  const std::string target =
      (kind == IdKind::Study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(options.id);
  const std::string action = (kind == IdKind::Study ? "study " : "job ") + options.id;
  const HttpResult response = expectOk(ctx.http.get(target), action);
  if (mode == OutputMode::Json) {
    printBody(response.body);
  } else if (kind == IdKind::Study) {
    printStudyTable(parseObject(response, action));
  } else {
    printJobTable(parseObject(response, action));
  }
  return kExitSuccess;
}

int fetchResultsCommand(Context& ctx, const FetchResultsOptions& options) {
  const OutputMode mode = ctx.mode(OutputMode::Json);
  const IdKind kind = resolveKind(ctx, options.id, options.kind);
  const bool study = kind == IdKind::Study;
  const std::string target =
      (study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(options.id) + "/results";
  const std::string action = std::string("results of ") + (study ? "study " : "job ") + options.id;
  const HttpResult response = expectOk(ctx.http.get(target), action);
  if (mode == OutputMode::Json) {
    printBody(response.body);
  } else if (study) {
    printStudyResultsTable(parseObject(response, action));
  } else {
    printJobResultsTable(parseObject(response, action));
  }
  return kExitSuccess;
}

int fetchTableCommand(Context& ctx, const FetchTableOptions& options) {
  requireId(options.id);
  const bool particles = options.table == "particles";
  if (options.format != "csv" && options.format != "json" && options.format != "lammps" &&
      !(particles && options.format == "lammps-data")) {
    throw usageError((particles ? "--format must be csv, json, lammps or lammps-data, not "
                                : "--format must be csv, json or lammps, not ") +
                     options.format);
  }
  const std::string target =
      "/v1/jobs/" + pathSegment(options.id) + "/" + options.table + "?format=" + options.format;
  const std::string action = options.table + " of job " + options.id;
  OutputFile out(options.outFile);
  const HttpResult response =
      ctx.http.getStreamed(target, [&out](std::string_view piece) { out.write(piece); });
  if (!response.ok()) throwHttpError(response, action);
  out.commit();
  if (!out.toStdout()) {
    std::fprintf(stderr, "wrote %s (%zu bytes)\n", options.outFile.c_str(), out.bytes());
  }
  return kExitSuccess;
}

int fetchPlotCommand(Context& ctx, const FetchPlotOptions& options) {
  const IdKind kind = resolveKind(ctx, options.id, options.kind);
  const std::string base =
      (kind == IdKind::Study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(options.id) + "/plots";
  const std::string owner = (kind == IdKind::Study ? "study " : "job ") + options.id;
  if (options.name.empty()) {
    // listing: no file to write, so `-o json|table` after the verb is the output mode
    OutputMode mode = ctx.mode(OutputMode::Table);
    if (options.outFile == "json") mode = OutputMode::Json;
    if (options.outFile == "table") mode = OutputMode::Table;
    const HttpResult response = expectOk(ctx.http.get(base), "plots of " + owner);
    if (mode == OutputMode::Json) {
      printBody(response.body);
      return kExitSuccess;
    }
    const json::object body = parseObject(response, "plots of " + owner);
    std::printf("plots of %s:\n", owner.c_str());
    if (const json::array* names = arrayAt(body, "plots")) {
      for (const auto& n : *names) std::printf("  %s\n", cell(n).c_str());
    }
    std::printf("fetch one: granctl fetch plot %s NAME -o NAME.svg\n", options.id.c_str());
    return kExitSuccess;
  }
  std::string name = options.name;
  if (name.size() > 4 && name.ends_with(".svg")) name.resize(name.size() - 4);
  const std::string path = options.outFile.empty() ? name + ".svg" : options.outFile;
  OutputFile out(path);
  const HttpResult response =
      ctx.http.getStreamed(base + "/" + percentEncode(name) + ".svg",
                           [&out](std::string_view piece) { out.write(piece); });
  if (!response.ok()) throwHttpError(response, "plot " + name + " of " + owner);
  out.commit();
  if (!out.toStdout()) std::fprintf(stderr, "wrote %s (%zu bytes)\n", path.c_str(), out.bytes());
  return kExitSuccess;
}

int cancelCommand(Context& ctx, const std::string& id) {
  const OutputMode mode = ctx.mode(OutputMode::Table);
  const IdKind kind = resolveKind(ctx, id, std::nullopt);
  if (kind == IdKind::Job) {
    const HttpResult response = expectOk(
        ctx.http.post("/v1/jobs/" + pathSegment(id) + "/cancel", "{}"), "cancel job " + id);
    if (mode == OutputMode::Json) {
      printBody(response.body);
    } else {
      std::printf("cancelled job %s (state %s)\n", id.c_str(),
                  stringAt(parseObject(response, "cancel"), "state").c_str());
    }
    return kExitSuccess;
  }
  // a study: cancel its unfinished jobs
  const std::string action = "cancel study " + id;
  const json::object study =
      parseObject(expectOk(ctx.http.get("/v1/studies/" + pathSegment(id)), action), action);
  json::array cancelled;
  int finished = 0;
  if (const json::array* jobs = arrayAt(study, "jobs")) {
    for (const auto& j : *jobs) {
      if (!j.is_object()) continue;
      const std::string jobId = stringAt(j.get_object(), "id");
      const std::string state = stringAt(j.get_object(), "state");
      if (state != "queued" && state != "running") {
        ++finished;
        continue;
      }
      const HttpResult r = ctx.http.post("/v1/jobs/" + pathSegment(jobId) + "/cancel", "{}");
      if (r.ok()) {
        cancelled.emplace_back(jobId);
      } else if (r.status == 409) {
        ++finished;  // ended meanwhile
      } else {
        throwHttpError(r, "cancel job " + jobId + " of study " + id);
      }
    }
  }
  if (mode == OutputMode::Json) {
    // no single server body to pass through: say what was done
    printBody(json::serialize(json::object{{"study", id}, {"cancelled", cancelled}}));
  } else {
    std::printf("study %s: cancelled %zu jobs; %d had already ended\n", id.c_str(),
                cancelled.size(), finished);
  }
  return kExitSuccess;
}

int queryCommand(Context& ctx, const std::string& sql) {
  if (sql.empty()) throw usageError("query needs an SQL statement");
  const HttpResult response =
      expectOk(ctx.http.get("/v1/query?sql=" + percentEncode(sql)), "query");
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(response.body);
    return kExitSuccess;
  }
  const json::object body = parseObject(response, "query");
  std::vector<std::string> header;
  if (const json::array* columns = arrayAt(body, "columns")) {
    for (const auto& c : *columns) header.push_back(cell(c));
  }
  TextTable table(header);
  if (const json::array* rows = arrayAt(body, "rows")) {
    for (const auto& r : *rows) {
      std::vector<std::string> row;
      if (r.is_array()) {
        for (const auto& v : r.get_array()) row.push_back(v.is_null() ? "NULL" : cell(v));
      } else if (r.is_object()) {
        for (const auto& c : header) {
          const json::value* v = r.get_object().if_contains(c);
          row.push_back(v == nullptr || v->is_null() ? "NULL" : cell(*v));
        }
      }
      table.addRow(std::move(row));
    }
  }
  table.print(stdout);
  const auto truncated = body.if_contains("truncated");
  std::printf("(%s rows%s)\n", cellAt(body, "row_count").c_str(),
              truncated != nullptr && truncated->is_bool() && truncated->get_bool()
                  ? ", truncated at the server's row limit"
                  : "");
  return kExitSuccess;
}

int studiesCommand(Context& ctx, std::optional<int> limit) {
  std::string target = "/v1/studies";
  if (limit) target += "?limit=" + std::to_string(*limit);
  const HttpResult response = expectOk(ctx.http.get(target), "studies");
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(response.body);
    return kExitSuccess;
  }
  const json::object body = parseObject(response, "studies");
  TextTable table({"STUDY", "NAME", "CREATED"});
  if (const json::array* studies = arrayAt(body, "studies")) {
    for (const auto& s : *studies) {
      if (!s.is_object()) continue;
      const json::object& o = s.get_object();
      table.addRow({stringAt(o, "id"), stringAt(o, "name"), timeCell(o, "created_at")});
    }
  }
  if (table.size() == 0) {
    std::printf("no studies (submit one: granctl submit client/examples/quickstart-study.json)\n");
  } else {
    table.print(stdout);
  }
  return kExitSuccess;
}

int jobsCommand(Context& ctx, const JobsOptions& options) {
  std::string query;
  auto add = [&query](const std::string& key, const std::string& value) {
    query += (query.empty() ? "?" : "&") + key + "=" + percentEncode(value);
  };
  if (!options.state.empty()) add("state", options.state);
  if (!options.study.empty()) add("study", options.study);
  if (options.limit) add("limit", std::to_string(*options.limit));
  const HttpResult response = expectOk(ctx.http.get("/v1/jobs" + query), "jobs");
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(response.body);
  } else {
    printJobsTable(parseObject(response, "jobs"), false);
  }
  return kExitSuccess;
}

}  // namespace granular::client
