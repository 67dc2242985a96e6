#include "granular/client/Commands.hpp"

#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>

#include <boost/json.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <optional>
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
/// Longest error text in a table's ERROR cell.
constexpr std::size_t kMaxErrorCell = 60;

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

/// A number for people: 4 significant digits, a plain exponent ("1e-8", "6.473", "1.39e+05").
std::string number4(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  std::string text = buf;
  // "1e-08" -> "1e-8", "1e+05" -> "1e+5"
  if (const auto e = text.find('e'); e != std::string::npos && e + 2 < text.size()) {
    std::size_t digits = e + 2;
    while (digits + 1 < text.size() && text[digits] == '0') text.erase(digits, 1);
  }
  return text;
}

/// A value as a table cell: strings bare, null as "-", numbers to 4 significant digits,
/// arrays and objects with their numbers so too ("[6.473, 13.9]").
std::string cell(const json::value& v) {
  if (v.is_string()) return std::string(v.get_string());
  if (v.is_null()) return "-";
  if (v.is_double()) return number4(v.get_double());
  if (v.is_array()) {
    std::string text = "[";
    for (const auto& item : v.get_array()) {
      if (text.size() > 1) text += ", ";
      text += cell(item);
    }
    return text + "]";
  }
  if (v.is_object()) {
    std::string text = "{";
    for (const auto& [k, item] : v.get_object()) {
      if (text.size() > 1) text += ", ";
      text += std::string(k) + ": " + cell(item);
    }
    return text + "}";
  }
  return json::serialize(v);
}

std::string cellAt(const json::object& o, std::string_view key) {
  const json::value* v = o.if_contains(key);
  return v == nullptr ? "-" : cell(*v);
}

/// "m ± s" (both to 4 significant digits), or "m" without an error.
std::string withError(double mean, std::optional<double> error) {
  if (!error || !std::isfinite(*error)) return number4(mean);
  return number4(mean) + " ± " + number4(*error);
}

/// {"mean": m, "stderr": s} → "m ± s"; a plain value as a cell.
std::string meanCell(const json::value* v) {
  if (v == nullptr) return "-";
  if (v->is_object()) {
    const auto& o = v->get_object();
    const auto mean = numberAt(o, "mean");
    if (!mean) return cellAt(o, "mean");
    return withError(*mean, numberAt(o, "stderr"));
  }
  return cell(*v);
}

/// Seconds since the epoch as RFC 3339 UTC, "2025-01-31T09:15:02Z".
std::string rfc3339(double epochSeconds) {
  const std::time_t seconds = static_cast<std::time_t>(std::floor(epochSeconds));
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buf;
}

std::string timeCell(const json::object& o, std::string_view key) {
  const auto t = numberAt(o, key);
  return t ? rfc3339(*t) : "-";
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

/// The ClientError for a non-2xx response: 4xx is the caller's input (2), except 404 (no such
/// thing: 1) and 409 (not in a state that allows it: 1); 5xx and anything else is a failure (1).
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
  if (r.status == 401) {
    text += "; give --token-file, GRANCTL_TOKEN or the daemon's --data-dir (its DATA/token)";
  }
  const bool input = r.status >= 400 && r.status < 500 && r.status != 404 && r.status != 409;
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

/// `-o json`: the body's bytes exactly, ended by a newline (added when the body has none).
void printBody(const std::string& body) {
  std::fwrite(body.data(), 1, body.size(), stdout);
  if (body.empty() || body.back() != '\n') std::fputc('\n', stdout);
  std::fflush(stdout);
}

std::string pathSegment(const std::string& id) { return percentEncode(id); }

void requireId(const std::string& id) {
  if (id.empty()) throw usageError("an ID is required");
}

/// The ids of every job and study the server lists (for prefix matching).
std::vector<std::pair<IdKind, std::string>> knownIds(Context& ctx, std::optional<IdKind> only) {
  std::vector<std::pair<IdKind, std::string>> out;
  auto collect = [&](IdKind kind, const std::string& target, const char* key) {
    if (only && *only != kind) return;
    const json::object body = parseObject(expectOk(ctx.http.get(target), key), key);
    if (const json::array* list = arrayAt(body, key)) {
      for (const auto& item : *list) {
        if (item.is_object()) out.emplace_back(kind, stringAt(item.get_object(), "id"));
      }
    }
  };
  collect(IdKind::Job, "/v1/jobs?limit=10000", "jobs");
  collect(IdKind::Study, "/v1/studies?limit=10000", "studies");
  return out;
}

const char* kindName(IdKind kind) { return kind == IdKind::Job ? "job" : "study"; }

}  // namespace

ResolvedId resolveId(Context& ctx, const std::string& id, std::optional<IdKind> only) {
  requireId(id);
  // the full id: one GET each
  for (const IdKind kind : {IdKind::Job, IdKind::Study}) {
    if (only && *only != kind) continue;
    const std::string target =
        (kind == IdKind::Job ? "/v1/jobs/" : "/v1/studies/") + pathSegment(id);
    const HttpResult r = ctx.http.get(target);
    if (r.ok()) return {kind, id};
    if (r.status != 404) throwHttpError(r, std::string(kindName(kind)) + " " + id);
  }
  // a unique prefix of one
  std::vector<std::pair<IdKind, std::string>> matches;
  if (id.size() < kFullIdLength) {
    for (auto& [kind, full] : knownIds(ctx, only)) {
      if (full.compare(0, id.size(), id) == 0) matches.emplace_back(kind, full);
    }
  }
  if (matches.size() == 1) return {matches.front().first, matches.front().second};
  if (matches.size() > 1) {
    std::string list;
    for (std::size_t k = 0; k < matches.size() && k < 8; ++k) {
      list +=
          (k == 0 ? "" : ", ") + std::string(kindName(matches[k].first)) + " " + matches[k].second;
    }
    if (matches.size() > 8) list += ", ... (" + std::to_string(matches.size()) + " in all)";
    throw usageError("the ID prefix " + id + " is ambiguous: " + list + "; give more characters");
  }
  const std::string what =
      only ? std::string("no ") + kindName(*only) : std::string("no job or study");
  throw failure(what + " " + id + " on " + ctx.http.server().url +
                " (granctl jobs / granctl studies list them)");
}

namespace {

/// Asks the server whether `id` (or a unique prefix of one) is a job or a study.
IdKind resolveKind(Context& ctx, std::string& id, std::optional<IdKind> forced) {
  const ResolvedId resolved = resolveId(ctx, id, forced);
  id = resolved.id;
  return resolved.kind;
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

/// Longest a watcher waits for a daemon that went away (a restart) before giving up.
constexpr std::chrono::seconds kRestartGrace{60};
/// Longest pause between two attempts to reach a daemon that went away.
constexpr std::chrono::milliseconds kMaxBackoff{5000};

/// Keeps a watcher going while granulard restarts: a NetworkError pauses (the poll interval,
/// doubled each time up to kMaxBackoff) until kRestartGrace has passed since the first one.
class RestartTolerance {
 public:
  RestartTolerance(const Context& ctx, std::FILE* notes) : m_ctx(ctx), m_notes(notes) {}

  /// After a failed round: says so once, pauses, or rethrows when the grace time is over.
  void pause(const NetworkError& e) {
    const auto now = std::chrono::steady_clock::now();
    if (!m_since) {
      m_since = now;
      m_backoff = m_ctx.pollInterval;
      std::fprintf(m_notes, "granctl: %s; retrying for up to %llds\n", e.what(),
                   static_cast<long long>(kRestartGrace.count()));
      std::fflush(m_notes);
    }
    if (now - *m_since >= kRestartGrace) throw;
    std::this_thread::sleep_for(m_backoff);
    m_backoff = std::min(m_backoff * 2, kMaxBackoff);
  }
  /// After a good round.
  void reset() {
    if (m_since) {
      std::fprintf(m_notes, "granctl: %s answers again\n", m_ctx.http.server().url.c_str());
      std::fflush(m_notes);
    }
    m_since.reset();
  }

 private:
  const Context& m_ctx;
  std::FILE* m_notes;
  std::optional<std::chrono::steady_clock::time_point> m_since;
  std::chrono::milliseconds m_backoff{1000};
};

WatchOutcome watchStudy(Context& ctx, const std::string& id, ProgressView& view, std::FILE* notes) {
  const std::string action = "study " + id;
  RestartTolerance tolerance(ctx, notes);
  for (;;) {
    try {
      HttpResult studyResponse = expectOk(ctx.http.get("/v1/studies/" + pathSegment(id)), action);
      const json::object study = parseObject(studyResponse, action);
      const json::object jobsBody = parseObject(
          expectOk(ctx.http.get("/v1/jobs?limit=10000&study=" + percentEncode(id)), action),
          action);
      tolerance.reset();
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
    } catch (const NetworkError& e) {
      tolerance.pause(e);
      continue;
    }
    sleepFor(ctx);
  }
}

WatchOutcome watchJob(Context& ctx, const std::string& id, ProgressView& view, std::FILE* notes) {
  const std::string action = "job " + id;
  RestartTolerance tolerance(ctx, notes);
  for (;;) {
    try {
      HttpResult response = expectOk(ctx.http.get("/v1/jobs/" + pathSegment(id)), action);
      tolerance.reset();
      const json::object job = parseObject(response, action);
      std::vector<JobProgress> list{progressOf(job, paramsLabel(job))};
      view.update("job " + id + ": " + list.front().state, list);
      if (!list.front().pending()) return {std::move(response.body), std::move(list)};
    } catch (const NetworkError& e) {
      tolerance.pause(e);
      continue;
    }
    sleepFor(ctx);
  }
}

/// Watches every job that is queued or running now (and any that start while watching).
WatchOutcome watchAll(Context& ctx, ProgressView& view, std::FILE* notes) {
  std::set<std::string> tracked;
  RestartTolerance tolerance(ctx, notes);
  for (;;) {
    try {
      HttpResult response = expectOk(ctx.http.get("/v1/jobs?limit=10000"), "jobs");
      tolerance.reset();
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
    } catch (const NetworkError& e) {
      tolerance.pause(e);
      continue;
    }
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
// what a stored result says beyond its state

/// What a succeeded job's stored result says beyond its state: whether the run settled, how it
/// ended, and the result's warnings.
struct ResultNotes {
  bool settled = true;
  std::string criterion;  ///< packing.settle_criterion ("time_limit", "kinetic", ...)
  std::vector<std::string> warnings;
};

/// The notes of every stored result (one read-only query), by job id; empty when the query
/// cannot be run.
std::map<std::string, ResultNotes> resultNotesByJob(Context& ctx) {
  std::map<std::string, ResultNotes> out;
  const std::string sql =
      "SELECT j.id, json_extract(r.packing, '$.settled'), "
      "json_extract(r.packing, '$.settle_criterion'), r.warnings FROM results r "
      "JOIN jobs j ON j.key = r.job";
  try {
    const HttpResult r = ctx.http.get("/v1/query?sql=" + percentEncode(sql));
    if (!r.ok()) return out;
    const json::object body = parseObject(r, "query");
    if (const json::array* rows = arrayAt(body, "rows")) {
      for (const auto& row : *rows) {
        if (!row.is_array() || row.get_array().size() < 4) continue;
        const auto& a = row.get_array();
        if (!a[0].is_string()) continue;
        ResultNotes notes;
        notes.settled =
            (a[1].is_int64() && a[1].get_int64() != 0) || (a[1].is_bool() && a[1].get_bool());
        if (a[2].is_string()) notes.criterion = std::string(a[2].get_string());
        if (a[3].is_string()) {
          boost::system::error_code ec;
          const json::value list = json::parse(a[3].get_string(), ec);
          if (!ec && list.is_array()) {
            for (const auto& w : list.get_array()) {
              if (w.is_string()) notes.warnings.emplace_back(w.get_string());
            }
          }
        }
        out[std::string(a[0].get_string())] = std::move(notes);
      }
    }
  } catch (const ClientError&) {
    out.clear();  // the listing goes on without the notes
  }
  return out;
}

/// "succeeded (time limit, not settled)" for a succeeded job whose run did not settle, else the
/// state as it is.
std::string stateWithSettle(const std::string& state, const ResultNotes* notes) {
  if (state != "succeeded" || notes == nullptr || notes->settled) return state;
  std::string end = notes->criterion.empty() ? std::string("run end") : notes->criterion;
  std::replace(end.begin(), end.end(), '_', ' ');
  return state + " (" + end + ", not settled)";
}

/// The notes of the packing block and warnings list of one job's results.
ResultNotes notesOfResults(const json::object& results) {
  ResultNotes notes;
  if (const json::object* packing = objectAt(results, "packing")) {
    const json::value* settled = packing->if_contains("settled");
    notes.settled = settled == nullptr || !settled->is_bool() || settled->get_bool();
    notes.criterion = stringAt(*packing, "settle_criterion");
  }
  if (const json::array* warnings = arrayAt(results, "warnings")) {
    for (const auto& w : *warnings) {
      if (w.is_string()) notes.warnings.emplace_back(w.get_string());
    }
  }
  return notes;
}

/// "warnings" and one line per warning of each job that has any, in the order of ids.
void printWarnings(const std::vector<std::string>& ids,
                   const std::map<std::string, ResultNotes>& notes) {
  bool header = false;
  for (const auto& id : ids) {
    const auto it = notes.find(id);
    if (it == notes.end()) continue;
    for (const auto& w : it->second.warnings) {
      if (!header) std::printf("\nwarnings\n");
      header = true;
      std::printf("  %s  %s\n", id.c_str(), w.c_str());
    }
  }
}

// ---------------------------------------------------------------------------------------------
// tables

/// Whether any job of a study's answer has succeeded.
bool hasSucceededJob(const json::object& study) {
  if (const json::array* jobs = arrayAt(study, "jobs")) {
    for (const auto& j : *jobs) {
      if (j.is_object() && stringAt(j.get_object(), "state") == "succeeded") return true;
    }
  }
  return false;
}

/// The study's fields and its jobs; a succeeded job that did not settle says so in STATE, and
/// the warnings of the jobs' results follow the table (notes: by job id, may be empty).
void printStudyTable(const json::object& study,
                     const std::map<std::string, ResultNotes>& notes = {}) {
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
  std::vector<std::string> ids;
  if (const json::array* jobs = arrayAt(study, "jobs")) {
    for (const auto& j : *jobs) {
      if (!j.is_object()) continue;
      const json::object& o = j.get_object();
      char progress[16];
      std::snprintf(progress, sizeof progress, "%.1f%%",
                    100.0 * numberAt(o, "progress").value_or(0));
      const std::string id = stringAt(o, "id");
      const auto it = notes.find(id);
      ids.push_back(id);
      table.addRow(
          {id, labelOf(objectAt(o, "sweep")),
           stateWithSettle(stringAt(o, "state"), it == notes.end() ? nullptr : &it->second),
           progress});
    }
  }
  std::printf("\n");
  table.print(stdout);
  printWarnings(ids, notes);
}

/// The job's fields; with the notes of its results (a succeeded job), whether it settled and
/// its warnings.
void printJobTable(const json::object& job, const std::optional<ResultNotes>& notes = {}) {
  const JobProgress p = progressOf(job, "");
  std::printf("job      %s\n", p.id.c_str());
  std::printf("state    %s\n", stateWithSettle(p.state, notes ? &*notes : nullptr).c_str());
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
  if (notes) {
    for (const auto& w : notes->warnings) std::printf("warning  %s\n", w.c_str());
  }
}

/// Flattens a job's params into "key" → cell ("settle.max_time" for nested objects), in order.
void flattenParams(const json::object& o, const std::string& prefix,
                   std::vector<std::pair<std::string, std::string>>& out) {
  for (const auto& [k, v] : o) {
    const std::string key = prefix + std::string(k);
    if (v.is_object()) {
      flattenParams(v.get_object(), key + ".", out);
    } else {
      out.emplace_back(key, cell(v));
    }
  }
}

/// Whether each succeeded job settled (from the stored packing blocks, one query), "yes"/"no";
/// empty when the query cannot be run.
std::map<std::string, std::string> settledByJob(Context& ctx) {
  std::map<std::string, std::string> out;
  for (const auto& [id, notes] : resultNotesByJob(ctx)) out[id] = notes.settled ? "yes" : "no";
  return out;
}

/// The jobs as a table: JOB, STUDY, STATE, PROGRESS, a column for every parameter that differs
/// between the rows (scene, n, law, mu, seed when none does), SETTLED, WALL, ERROR.
void printJobsTable(Context& ctx, const json::object& body, bool pendingOnly) {
  struct Row {
    JobProgress progress;
    std::string study;
    std::vector<std::pair<std::string, std::string>> params;
  };
  std::vector<Row> rows;
  std::vector<JobProgress> all;
  if (const json::array* jobs = arrayAt(body, "jobs")) {
    for (const auto& j : *jobs) {
      if (!j.is_object()) continue;
      const json::object& o = j.get_object();
      Row row{progressOf(o, ""), "-", {}};
      all.push_back(row.progress);
      if (pendingOnly && !row.progress.pending()) continue;
      if (const json::array* studies = arrayAt(o, "studies"); studies && !studies->empty()) {
        row.study = cell(studies->front()).substr(0, 12);
        if (studies->size() > 1) row.study += " +" + std::to_string(studies->size() - 1);
      }
      if (const json::object* params = objectAt(o, "params"))
        flattenParams(*params, "", row.params);
      rows.push_back(std::move(row));
    }
  }
  // the swept columns: keys whose values differ between the rows, in their order
  std::vector<std::string> keys;
  std::map<std::string, std::set<std::string>> values;
  for (const auto& row : rows) {
    for (const auto& [k, v] : row.params) {
      if (!values.contains(k)) keys.push_back(k);
      values[k].insert(v);
    }
  }
  std::vector<std::string> swept;
  for (const auto& k : keys) {
    std::size_t present = 0;
    for (const auto& row : rows) {
      present += std::any_of(row.params.begin(), row.params.end(),
                             [&k](const auto& kv) { return kv.first == k; });
    }
    if (values[k].size() > 1 || present < rows.size()) swept.push_back(k);
  }
  if (swept.empty()) {
    for (const char* k : {"scene", "n", "law", "mu", "seed"}) {
      if (values.contains(k)) swept.emplace_back(k);
    }
  }
  const auto settled = rows.empty() ? std::map<std::string, std::string>{} : settledByJob(ctx);

  std::vector<std::string> header{"JOB", "STUDY", "STATE", "PROGRESS"};
  for (const auto& k : swept) {
    std::string upper = k;
    std::transform(upper.begin(), upper.end(), upper.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::toupper(ch)); });
    header.push_back(upper);
  }
  for (const char* h : {"SETTLED", "WALL", "ERROR"}) header.emplace_back(h);
  TextTable table(header);
  for (const auto& row : rows) {
    const JobProgress& p = row.progress;
    char progress[16];
    std::snprintf(progress, sizeof progress, "%.1f%%",
                  100.0 * (p.state == "succeeded" ? 1.0 : p.fraction));
    std::vector<std::string> cells{p.id, row.study, p.state, progress};
    for (const auto& k : swept) {
      const auto it = std::find_if(row.params.begin(), row.params.end(),
                                   [&k](const auto& kv) { return kv.first == k; });
      cells.push_back(it == row.params.end() ? "-" : it->second);
    }
    const auto s = settled.find(p.id);
    cells.push_back(s == settled.end() ? "-" : s->second);
    cells.push_back(p.wallSeconds ? formatDuration(*p.wallSeconds) : "-");
    std::string error = p.error.empty() ? "-" : p.error;
    if (displayWidth(error) > kMaxErrorCell) error = error.substr(0, kMaxErrorCell) + "...";
    cells.push_back(error);
    table.addRow(std::move(cells));
  }
  if (pendingOnly) std::printf("%s\n", countsText(all).c_str());
  if (table.size() > 0) {
    if (pendingOnly) std::printf("\n");
    table.print(stdout);
  } else if (!pendingOnly) {
    std::printf("no jobs\n");
  }
}

/// One fit line: "a=0.91 ± 0.02  b=...  beta=..."; the error from the fit's stderr block (a
/// job) or from the aggregate over seeds (a study's {mean, stderr}); "skipped: why" for a job's
/// fit that was not tried.
void printFit(const char* name, const json::object& stats) {
  const json::object* block = objectAt(stats, name);
  if (block == nullptr) return;
  const json::object* fit = objectAt(*block, "fit");
  if (fit == nullptr) {
    const std::string skipped = stringAt(*block, "fit_skipped");
    if (!skipped.empty()) std::printf("  %-12s skipped: %s\n", name, skipped.c_str());
    return;
  }
  const json::object* errors = objectAt(*fit, "stderr");
  auto parameter = [&](const char* p) {
    const json::value* v = fit->if_contains(p);
    if (v != nullptr && v->is_number()) {
      return withError(v->to_number<double>(),
                       errors != nullptr ? numberAt(*errors, p) : std::nullopt);
    }
    return meanCell(v);
  };
  std::printf("  %-12s a=%s  b=%s  beta=%s\n", name, parameter("a").c_str(), parameter("b").c_str(),
              parameter("beta").c_str());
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
    throw usageError(name + " is empty (expected a study spec)");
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
    throw usageError(name + " is not a JSON object (expected a study spec)");
  }
  return text;
}

/// A file written as the body arrives: into a temporary file beside it, renamed over the
/// target by `commit` (removed otherwise). An existing target is refused unless `force`.
class OutputFile {
 public:
  OutputFile(const std::string& path, bool force) : m_path(path) {
    if (path.empty() || path == "-") {
      m_file = stdout;
      return;
    }
    struct stat info {};
    if (::lstat(path.c_str(), &info) == 0) {
      if (!S_ISREG(info.st_mode)) throw usageError(path + " exists and is not a regular file");
      if (!force) throw usageError(path + " exists (--force overwrites it)");
    }
    const std::filesystem::path target(path);
    const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
    std::string pattern = (dir / ("." + target.filename().string() + ".XXXXXX")).string();
    const int fd = ::mkstemp(pattern.data());
    if (fd < 0) throw usageError("cannot write " + path + ": " + std::strerror(errno));
    m_tmp = pattern;
    m_file = ::fdopen(fd, "wb");
    if (m_file == nullptr) {
      ::close(fd);
      std::remove(m_tmp.c_str());
      throw usageError("cannot write " + path + ": " + std::strerror(errno));
    }
    m_owned = true;
  }
  ~OutputFile() {
    if (!m_owned) return;
    if (m_file != nullptr) std::fclose(m_file);
    if (!m_committed) std::remove(m_tmp.c_str());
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
    if (!m_owned) {
      if (std::fflush(m_file) != 0)
        throw failure("cannot write stdout: " + std::string(std::strerror(errno)));
      m_committed = true;
      return;
    }
    const bool flushed = std::fflush(m_file) == 0 && ::fsync(::fileno(m_file)) == 0;
    const bool closed = std::fclose(m_file) == 0;
    m_file = nullptr;
    if (!flushed || !closed || std::rename(m_tmp.c_str(), m_path.c_str()) != 0) {
      throw failure("cannot write " + m_path + ": " + std::strerror(errno));
    }
    m_committed = true;
  }
  bool toStdout() const { return !m_owned; }
  std::size_t bytes() const { return m_bytes; }

 private:
  std::string describe() const { return m_owned ? m_path : "stdout"; }
  std::string m_path;
  std::string m_tmp;
  std::FILE* m_file = nullptr;
  bool m_owned = false;
  bool m_committed = false;
  std::size_t m_bytes = 0;
};

/// The per-study row of `granctl studies`: its state and job counts (GET /v1/studies/{id}).
std::pair<std::string, std::string> studyStateAndCounts(Context& ctx, const std::string& id) {
  const HttpResult r = ctx.http.get("/v1/studies/" + pathSegment(id));
  if (!r.ok()) return {"-", "-"};
  const json::object study = parseObject(r, "study " + id);
  std::string counts;
  std::int64_t total = 0;
  if (const json::object* c = objectAt(study, "counts")) {
    for (const char* s : {"running", "queued", "succeeded", "failed", "cancelled"}) {
      const std::int64_t n = integerAt(*c, s);
      total += n;
      if (n == 0) continue;
      counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + s;
    }
  }
  return {stringAt(study, "state"),
          std::to_string(total) + (counts.empty() ? "" : " (" + counts + ")")};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// verbs

int submitCommand(Context& ctx, const SubmitOptions& options) {
  const OutputMode mode = ctx.mode(OutputMode::Table);
  const std::string spec = readSpec(options.file);
  const std::string action =
      "submit " + (options.file == "-" ? std::string("stdin") : options.file);
  if (options.dryRun) {
    const HttpResult response =
        expectOk(ctx.http.post("/v1/studies?dry_run=1", spec), action + " (dry run)");
    if (mode == OutputMode::Json) {
      printBody(response.body);
      return kExitSuccess;
    }
    const json::object plan = parseObject(response, action);
    std::printf("valid: study %s  %s: %s jobs (%s new, %s already stored); nothing queued\n",
                stringAt(plan, "id").c_str(), stringAt(plan, "name").c_str(),
                std::to_string(arrayAt(plan, "jobs") ? arrayAt(plan, "jobs")->size() : 0).c_str(),
                cellAt(plan, "new_jobs").c_str(), cellAt(plan, "reused_jobs").c_str());
    TextTable table({"JOB", "SWEEP", "STORED"});
    if (const json::array* jobs = arrayAt(plan, "jobs")) {
      for (const auto& j : *jobs) {
        if (!j.is_object()) continue;
        const json::object& o = j.get_object();
        table.addRow({stringAt(o, "id"), labelOf(objectAt(o, "sweep")), cellAt(o, "stored_state")});
      }
    }
    table.print(stdout);
    return kExitSuccess;
  }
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
  const WatchOutcome outcome = watchStudy(ctx, id, view, stderr);
  if (mode == OutputMode::Json) {
    printBody(outcome.body);
  } else {
    std::printf("\nstudy %s: %s\n", id.c_str(), countsText(outcome.jobs).c_str());
    const bool anySucceeded =
        std::any_of(outcome.jobs.begin(), outcome.jobs.end(),
                    [](const JobProgress& j) { return j.state == "succeeded"; });
    if (anySucceeded) {
      const auto notes = resultNotesByJob(ctx);
      std::vector<std::string> ids;
      for (const JobProgress& j : outcome.jobs) {
        ids.push_back(j.id);
        const auto it = notes.find(j.id);
        if (j.state == "succeeded" && it != notes.end() && !it->second.settled)
          std::printf("job %s: %s\n", j.id.c_str(), stateWithSettle(j.state, &it->second).c_str());
      }
      printWarnings(ids, notes);
      std::printf("\n");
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
      const WatchOutcome outcome = watchAll(ctx, view, stderr);
      if (outcome.jobs.empty()) std::fprintf(progress, "no queued or running jobs\n");
      if (mode == OutputMode::Json) printBody(outcome.body);
      return outcomeExitCode(outcome.jobs);
    }
    const HttpResult response = expectOk(ctx.http.get("/v1/jobs?limit=10000"), "jobs");
    if (mode == OutputMode::Json) {
      printBody(response.body);
    } else {
      printJobsTable(ctx, parseObject(response, "jobs"), true);
    }
    return kExitSuccess;
  }

  std::string id = options.id;
  const IdKind kind = resolveKind(ctx, id, std::nullopt);
  if (options.watch) {
    ProgressView view(progress, isTerminal(progress));
    const WatchOutcome outcome =
        kind == IdKind::Study ? watchStudy(ctx, id, view, stderr) : watchJob(ctx, id, view, stderr);
    if (mode == OutputMode::Json) printBody(outcome.body);
    return outcomeExitCode(outcome.jobs);
  }
  const std::string target =
      (kind == IdKind::Study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(id);
  const std::string action = (kind == IdKind::Study ? "study " : "job ") + id;
  const HttpResult response = expectOk(ctx.http.get(target), action);
  if (mode == OutputMode::Json) {
    printBody(response.body);
  } else if (kind == IdKind::Study) {
    const json::object study = parseObject(response, action);
    printStudyTable(study, hasSucceededJob(study) ? resultNotesByJob(ctx)
                                                  : std::map<std::string, ResultNotes>{});
  } else {
    const json::object job = parseObject(response, action);
    std::optional<ResultNotes> notes;
    if (stringAt(job, "state") == "succeeded") {
      const HttpResult results = ctx.http.get(target + "/results");
      if (results.ok()) notes = notesOfResults(parseObject(results, "results of " + action));
    }
    printJobTable(job, notes);
  }
  return kExitSuccess;
}

int fetchResultsCommand(Context& ctx, const FetchResultsOptions& options) {
  const OutputMode mode = ctx.mode(OutputMode::Json);
  std::string id = options.id;
  const IdKind kind = resolveKind(ctx, id, options.kind);
  const bool study = kind == IdKind::Study;
  const std::string target = (study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(id) + "/results";
  const std::string action = std::string("results of ") + (study ? "study " : "job ") + id;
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
  const bool particles = options.table == "particles";
  if (options.format != "csv" && options.format != "json" && options.format != "lammps" &&
      !(particles && options.format == "lammps-data")) {
    throw usageError((particles ? "--format must be csv, json, lammps or lammps-data, not "
                                : "--format must be csv, json or lammps, not ") +
                     options.format);
  }
  if (ctx.requested) {
    throw usageError("fetch " + options.table +
                     " takes no -o/--output: the table's format is --format, a file is -O/--out");
  }
  const std::string id = resolveId(ctx, options.id, IdKind::Job).id;
  const std::string target =
      "/v1/jobs/" + pathSegment(id) + "/" + options.table + "?format=" + options.format;
  const std::string action = options.table + " of job " + id;
  OutputFile out(options.outFile, options.force);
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
  std::string id = options.id;
  const IdKind kind = resolveKind(ctx, id, options.kind);
  const std::string base =
      (kind == IdKind::Study ? "/v1/studies/" : "/v1/jobs/") + pathSegment(id) + "/plots";
  const std::string owner = (kind == IdKind::Study ? "study " : "job ") + id;
  if (options.name.empty()) {
    const HttpResult response = expectOk(ctx.http.get(base), "plots of " + owner);
    if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
      printBody(response.body);
      return kExitSuccess;
    }
    const json::object body = parseObject(response, "plots of " + owner);
    std::printf("plots of %s:\n", owner.c_str());
    if (const json::array* names = arrayAt(body, "plots")) {
      for (const auto& n : *names) std::printf("  %s\n", cell(n).c_str());
    }
    std::printf("fetch one: granctl fetch plot %s NAME -O NAME.svg\n", id.c_str());
    return kExitSuccess;
  }
  if (ctx.requested) {
    throw usageError("fetch plot ID NAME takes no -o/--output (an SVG); a file is -O/--out");
  }
  std::string name = options.name;
  if (name.size() > 4 && name.ends_with(".svg")) name.resize(name.size() - 4);
  const std::string path = options.outFile.empty() ? name + ".svg" : options.outFile;
  OutputFile out(path, options.force);
  const HttpResult response =
      ctx.http.getStreamed(base + "/" + percentEncode(name) + ".svg",
                           [&out](std::string_view piece) { out.write(piece); });
  if (!response.ok()) throwHttpError(response, "plot " + name + " of " + owner);
  out.commit();
  if (!out.toStdout()) std::fprintf(stderr, "wrote %s (%zu bytes)\n", path.c_str(), out.bytes());
  return kExitSuccess;
}

int fetchReportCommand(Context& ctx, const FetchReportOptions& options) {
  if (ctx.requested) {
    throw usageError("fetch report takes no -o/--output (an HTML page); a file is -O/--out");
  }
  const std::string id = resolveId(ctx, options.id, IdKind::Study).id;
  const std::string path = options.outFile.empty()
                               ? "report-" + id + (options.json ? ".json" : ".html")
                               : options.outFile;
  OutputFile out(path, options.force);
  const HttpResult response = ctx.http.getStreamed(
      "/v1/studies/" + pathSegment(id) + (options.json ? "/report.json" : "/report"),
      [&out](std::string_view piece) { out.write(piece); });
  if (!response.ok()) throwHttpError(response, "report of study " + id);
  out.commit();
  if (!out.toStdout()) std::fprintf(stderr, "wrote %s (%zu bytes)\n", path.c_str(), out.bytes());
  return kExitSuccess;
}

int cancelCommand(Context& ctx, const std::string& givenId) {
  const OutputMode mode = ctx.mode(OutputMode::Table);
  std::string id = givenId;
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

int deleteCommand(Context& ctx, const std::string& givenId) {
  const std::string id = resolveId(ctx, givenId, IdKind::Study).id;
  const std::string action = "delete study " + id;
  const HttpResult response = expectOk(ctx.http.del("/v1/studies/" + pathSegment(id)), action);
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(response.body);
    return kExitSuccess;
  }
  const json::object body = parseObject(response, action);
  const std::size_t deleted =
      arrayAt(body, "deleted_jobs") ? arrayAt(body, "deleted_jobs")->size() : 0;
  const std::size_t kept = arrayAt(body, "kept_jobs") ? arrayAt(body, "kept_jobs")->size() : 0;
  std::printf("deleted study %s and %zu jobs; kept %zu jobs another study uses\n", id.c_str(),
              deleted, kept);
  return kExitSuccess;
}

int logsCommand(Context& ctx, const std::string& givenId) {
  const std::string id = resolveId(ctx, givenId, IdKind::Job).id;
  const std::string action = "log of job " + id;
  const HttpResult response = ctx.http.getStreamed(
      "/v1/jobs/" + pathSegment(id) + "/log",
      [](std::string_view piece) { std::fwrite(piece.data(), 1, piece.size(), stdout); });
  if (!response.ok()) throwHttpError(response, action);
  std::fflush(stdout);
  return kExitSuccess;
}

int versionCommand(Context& ctx, const std::string& clientVersion) {
  const HttpResult response = expectOk(ctx.http.get("/healthz"), "version of the server");
  const json::object health = parseObject(response, "version of the server");
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(json::serialize(json::object{{"client", clientVersion}, {"server", health}}));
    return kExitSuccess;
  }
  std::printf("client  granctl %s\n", clientVersion.c_str());
  std::printf("server  granulard %s at %s (engine %s, schema %s)\n",
              stringAt(health, "version").c_str(), ctx.http.server().url.c_str(),
              stringAt(health, "engine_version").c_str(), cellAt(health, "schema_version").c_str());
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
  TextTable table({"STUDY", "NAME", "STATE", "JOBS", "CREATED"});
  if (const json::array* studies = arrayAt(body, "studies")) {
    for (const auto& s : *studies) {
      if (!s.is_object()) continue;
      const json::object& o = s.get_object();
      const auto [state, counts] = studyStateAndCounts(ctx, stringAt(o, "id"));
      table.addRow(
          {stringAt(o, "id"), stringAt(o, "name"), state, counts, timeCell(o, "created_at")});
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
  if (!options.study.empty()) add("study", resolveId(ctx, options.study, IdKind::Study).id);
  if (options.limit) add("limit", std::to_string(*options.limit));
  const HttpResult response = expectOk(ctx.http.get("/v1/jobs" + query), "jobs");
  if (ctx.mode(OutputMode::Table) == OutputMode::Json) {
    printBody(response.body);
  } else {
    printJobsTable(ctx, parseObject(response, "jobs"), false);
  }
  return kExitSuccess;
}

}  // namespace granular::client
