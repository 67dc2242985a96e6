#include "Api.hpp"

#include <algorithm>
#include <atomic>
#include <boost/json.hpp>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <unistd.h>
#include <cmath>
#include <set>

#include "JobFiles.hpp"
#include "OpenApiDocument.hpp"
#include "Report.hpp"
#include "StaticFiles.hpp"
#include "common/DiskSpace.hpp"
#include "common/Log.hpp"
#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/LammpsFormat.hpp"
#include "granular/schema/NumberText.hpp"
#include "granular/schema/PackingTables.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"
#include "granular/schema/StatisticsJson.hpp"
#include "jobs/Sha256.hpp"
#include "jobs/SpeedAccuracy.hpp"
#include "jobs/StudyPlanner.hpp"

namespace granular::server {

namespace json = boost::json;
using schema::Contact;
using schema::JobRecord;
using schema::JobState;
using schema::Particle;

namespace {

constexpr std::size_t kMaxPlotName = 64;
constexpr int kDefaultListLimit = 1000;

json::value parseStored(const std::string& text) {
  if (text.empty()) return nullptr;
  boost::system::error_code ec;
  json::value v = json::parse(text, ec);
  return ec ? json::value(nullptr) : v;
}

json::value optionalValue(const std::optional<double>& v) {
  if (v && std::isfinite(*v)) return *v;
  return nullptr;
}

/// A job as the API shows it; `waitingReason`: why a queued job does not start (empty: none).
json::object jobJson(const JobRecord& j, const std::vector<std::string>& studies,
                     const std::string& waitingReason) {
  json::array studyIds;
  for (const auto& s : studies) studyIds.emplace_back(s);
  std::optional<double> wall;
  if (j.startedAt && j.finishedAt) wall = *j.finishedAt - *j.startedAt;
  return json::object{
      {"id", j.id},
      {"state", schema::jobStateName(j.state)},
      {"params", parseStored(j.params)},
      {"analysis", parseStored(j.analysis)},
      {"seed", j.seed},
      {"attempts", j.attempts},
      {"progress", json::object{{"fraction", j.progress},
                                {"step", j.step},
                                {"steps_max", j.stepsMax},
                                {"ke", optionalValue(j.kineticEnergy)},
                                {"particle_steps_per_s", optionalValue(j.particleStepsPerSecond)}}},
      {"created_at", j.createdAt},
      {"started_at", optionalValue(j.startedAt)},
      {"finished_at", optionalValue(j.finishedAt)},
      {"wall_s", optionalValue(wall)},
      {"error", parseStored(j.error)},
      {"engine_version", j.engineVersion},
      {"executor", j.executor.empty() ? json::value(nullptr) : json::value(j.executor)},
      {"worker_pid", j.workerPid ? json::value(*j.workerPid) : json::value(nullptr)},
      {"executor_request",
       j.executorRequest.empty() ? json::value(nullptr) : parseStored(j.executorRequest)},
      {"slurm_job_id", j.slurmJobId ? json::value(*j.slurmJobId) : json::value(nullptr)},
      {"waiting_reason", j.state == JobState::Queued && !waitingReason.empty()
                             ? json::value(waitingReason)
                             : json::value(nullptr)},
      {"hash", j.hash},
      {"studies", studyIds}};
}

/// Overall state of a set of jobs.
std::string summaryState(const std::map<std::string, int>& counts) {
  auto count = [&](const char* s) {
    const auto it = counts.find(s);
    return it == counts.end() ? 0 : it->second;
  };
  if (count("running") > 0) return "running";
  if (count("queued") > 0) return "queued";
  if (count("failed") > 0) return "failed";
  if (count("cancelled") > 0) return "cancelled";
  return "succeeded";
}

/// One table row in the requested format (schema's PackingTables spells the columns).
void appendContact(std::string& out, const Contact& c, bool csv) {
  csv ? schema::appendContactCsv(out, c) : schema::appendContactJson(out, c);
}

void appendParticle(std::string& out, const Particle& p, bool csv) {
  csv ? schema::appendParticleCsv(out, p) : schema::appendParticleJson(out, p);
}

/// A streamed table: CSV with a header line, or {"job": id, "<name>": [objects]}.
template <class Cursor, class Row, class Append>
BodyProducer tableProducer(std::shared_ptr<Cursor> cursor, bool csv, std::string header,
                           std::string jsonPrefix, Append append) {
  auto started = std::make_shared<bool>(false);
  auto first = std::make_shared<bool>(true);
  return [=](std::string& out) {
    if (!*started) {
      out += csv ? header : jsonPrefix;
      *started = true;
    }
    Row row;
    for (int k = 0; k < Api::kRowsPerChunk; ++k) {
      if (!cursor->next(row)) {
        if (!csv) out += "]}\n";
        return false;
      }
      if (!csv) {
        if (!*first) out += ',';
        *first = false;
      }
      append(out, row, csv);
    }
    return true;
  };
}

/// Checks that only `allowed` query parameters are present.
std::optional<HttpResponse> rejectUnknownParameters(const HttpRequest& request,
                                                    const std::set<std::string>& allowed) {
  for (const auto& [key, value] : request.query) {
    if (!allowed.contains(key)) {
      return errorResponse(400, "unknown_parameter", "unknown query parameter " + key, key);
    }
  }
  return std::nullopt;
}

/// Parses ?format= of a table download: json (default), csv, lammps (a dump frame: `dump local`
/// for the contacts, `dump custom` for the particles) and, for the particles, lammps-data (a
/// data file of atom_style sphere).
std::optional<HttpResponse> parseFormat(const HttpRequest& request, bool particles,
                                        TableFormat& format) {
  const auto it = request.query.find("format");
  format = TableFormat::Json;
  if (it == request.query.end() || it->second == "json") return std::nullopt;
  if (it->second == "csv") {
    format = TableFormat::Csv;
    return std::nullopt;
  }
  if (it->second == "lammps") {
    format = TableFormat::Lammps;
    return std::nullopt;
  }
  if (particles && it->second == "lammps-data") {
    format = TableFormat::LammpsData;
    return std::nullopt;
  }
  return errorResponse(400, "invalid_parameter",
                       particles ? "format must be json, csv, lammps or lammps-data"
                                 : "format must be json, csv or lammps",
                       "format");
}

/// A streamed body made of parts in turn; a part appends a piece and returns true while it has
/// more (kRowsPerChunk rows a piece for the rows of a cursor).
using BodyPart = std::function<bool(std::string& out)>;

BodyProducer sequence(std::vector<BodyPart> parts) {
  auto next = std::make_shared<std::size_t>(0);
  auto shared = std::make_shared<std::vector<BodyPart>>(std::move(parts));
  return [next, shared](std::string& out) {
    while (*next < shared->size()) {
      if ((*shared)[*next](out)) return true;
      ++*next;
      if (!out.empty()) return *next < shared->size();
    }
    return false;
  };
}

BodyPart textPart(std::string text) {
  return [text = std::move(text)](std::string& out) {
    out += text;
    return false;
  };
}

template <class Cursor, class Row>
BodyPart rowsPart(std::shared_ptr<Cursor> cursor, void (*append)(std::string&, const Row&)) {
  return [cursor, append](std::string& out) {
    Row row;
    for (int k = 0; k < Api::kRowsPerChunk; ++k) {
      if (!cursor->next(row)) return false;
      append(out, row);
    }
    return true;
  };
}

std::optional<HttpResponse> parseLimit(const HttpRequest& request, int& limit) {
  limit = kDefaultListLimit;
  const auto it = request.query.find("limit");
  if (it == request.query.end()) return std::nullopt;
  const std::string& text = it->second;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), limit);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || limit < 1 ||
      limit > Api::kMaxListLimit) {
    return errorResponse(
        400, "invalid_parameter",
        "limit must be an integer in [1, " + std::to_string(Api::kMaxListLimit) + "]", "limit");
  }
  return std::nullopt;
}

/// The study's kind from its stored spec ("sweep" unless it says otherwise).
std::string studyKind(const schema::StudyRecord& study) {
  const json::value spec = parseStored(study.spec);
  if (spec.is_object()) {
    if (const json::value* k = spec.get_object().if_contains("kind"); k && k->is_string()) {
      return std::string(k->get_string());
    }
  }
  return kStudyKindSweep;
}

HttpResponse jobNotFound(const std::string& id) {
  return errorResponse(404, "not_found", "no job " + id.substr(0, kIdLength * 2));
}

}  // namespace

Api::Api(schema::Store& store, JobManager& jobs, Metrics& metrics, ApiConfig config)
    : m_store(store),
      m_jobs(jobs),
      m_metrics(metrics),
      m_config(std::move(config)),
      m_studyCache(256, &store) {
  m_config.access.token = m_config.token;
  using P = PathParams;
  using R = HttpRequest;
  Router& r = m_router;
  r.add("POST", "/v1/studies", [this](const R& q, const P&) { return postStudy(q); });
  r.add("GET", "/v1/studies", [this](const R& q, const P&) { return listStudies(q); });
  r.add("GET", "/v1/studies/{id}", [this](const R&, const P& p) { return getStudy(p.at("id")); });
  r.add("DELETE", "/v1/studies/{id}",
        [this](const R&, const P& p) { return deleteStudy(p.at("id")); });
  r.add("GET", "/v1/studies/{id}/results",
        [this](const R&, const P& p) { return studyResults(p.at("id")); });
  r.add("GET", "/v1/studies/{id}/plots",
        [this](const R&, const P& p) { return studyPlotList(p.at("id")); });
  r.add("GET", "/v1/studies/{id}/plots/{name}.svg",
        [this](const R&, const P& p) { return studyPlot(p.at("id"), p.at("name")); });
  r.add("GET", "/v1/studies/{id}/report.json",
        [this](const R&, const P& p) { return studyReport(p.at("id"), false); });
  r.add("GET", "/v1/studies/{id}/report",
        [this](const R&, const P& p) { return studyReport(p.at("id"), true); });
  r.add("GET", "/v1/jobs", [this](const R& q, const P&) { return listJobs(q); });
  r.add("GET", "/v1/jobs/{id}", [this](const R&, const P& p) { return getJob(p.at("id")); });
  r.add("POST", "/v1/jobs/{id}/cancel",
        [this](const R&, const P& p) { return cancelJob(p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/log", [this](const R&, const P& p) { return jobLog(p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/results",
        [this](const R&, const P& p) { return jobResults(p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/contacts",
        [this](const R& q, const P& p) { return jobContacts(q, p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/particles",
        [this](const R& q, const P& p) { return jobParticles(q, p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/plots",
        [this](const R&, const P& p) { return jobPlotList(p.at("id")); });
  r.add("GET", "/v1/jobs/{id}/plots/{name}.svg",
        [this](const R&, const P& p) { return jobPlot(p.at("id"), p.at("name")); });
  r.add("GET", "/",
        [this](const R&, const P&) { return serveStaticFile(m_config.webRoot, "index.html"); });
  r.add("GET", "/web/{name}",
        [this](const R&, const P& p) { return serveStaticFile(m_config.webRoot, p.at("name")); });
  r.add("GET", "/v1/query", [this](const R& q, const P&) { return query(q); });
  r.add("GET", "/v1/openapi.json",
        [](const R&, const P&) { return jsonResponse(200, std::string(openApiDocument())); });
  r.add("GET", "/healthz", [this](const R&, const P&) { return health(); });
  r.add("GET", "/metrics", [this](const R&, const P&) { return this->metrics(); });
}

void Api::setListenAddress(const std::string& host, std::uint16_t port) {
  m_config.access.listenHost = host;
  m_config.access.listenPort = port;
}

HttpResponse Api::handle(const HttpRequest& request, std::string& route) const {
  if (auto refused = checkAccess(m_config.access, request)) {
    route = refused->status == 401 ? "unauthorised" : "refused";
    return *refused;
  }
  try {
    return m_router.route(request, &route);
  } catch (const std::exception& e) {
    if (isDiskFull(e)) {
      // a write found no room: the request changed nothing; reads go on being served
      logLine(std::string("disk full on ") + request.method + " " + route + ": " + e.what());
      return errorResponse(507, "disk_full",
                           std::string("no space left on device: ") + e.what() +
                               "; nothing was changed; free space on the data directory's file "
                               "system and try again");
    }
    logLine(std::string("internal error on ") + request.method + " " + route + ": " + e.what());
    return errorResponse(500, "internal", "internal error; see the daemon's log");
  }
}

HttpResponse Api::postStudy(const HttpRequest& request) const {
  StudyPlan plan;
  try {
    plan = planStudyText(request.body, m_config.planner);
  } catch (const JsonSyntaxError& e) {
    return errorResponse(400, "invalid_json", e.what());
  } catch (const schema::ConfigError& e) {
    if (e.field().empty()) return errorResponse(400, "invalid_spec", e.what());
    return errorResponse(400, "invalid_spec", e.what(), e.field());
  }
  // the analysis block, with the parser the worker runs it through (400 naming the field)
  std::set<std::string> analyses;
  for (const auto& job : plan.jobs) analyses.insert(job.analysis);
  for (const auto& text : analyses) {
    try {
      analysisConfigFromJson(parseStored(text));
    } catch (const schema::ConfigError& e) {
      return errorResponse(400, "invalid_spec", e.what(), e.field());
    }
  }
  if (auto bad = rejectUnknownParameters(request, {"dry_run"})) return *bad;
  std::lock_guard submitting(m_submitMutex);
  if (auto refused = checkQuota(m_config.access.quota, plan.jobs, m_store)) return *refused;
  if (const auto dry = request.query.find("dry_run"); dry != request.query.end()) {
    if (dry->second != "1" && dry->second != "true" && dry->second != "0" &&
        dry->second != "false") {
      return errorResponse(400, "invalid_parameter", "dry_run must be 1 or 0", "dry_run");
    }
    if (dry->second == "1" || dry->second == "true") {
      json::array jobs;
      int existing = 0;
      for (const auto& job : plan.jobs) {
        const auto stored = m_store.job(job.id);
        if (stored) ++existing;
        jobs.push_back(
            json::object{{"id", job.id},
                         {"sweep", parseStored(job.sweep)},
                         {"params", parseStored(job.params)},
                         {"analysis", parseStored(job.analysis)},
                         {"stored_state", stored ? json::value(schema::jobStateName(stored->state))
                                                 : json::value(nullptr)}});
      }
      const std::int64_t total = static_cast<std::int64_t>(plan.jobs.size());
      return jsonResponse(
          200, jsonText(json::object{{"dry_run", true},
                                     {"id", plan.study.id},
                                     {"name", plan.study.name},
                                     {"exists", m_store.study(plan.study.id).has_value()},
                                     {"new_jobs", total - existing},
                                     {"reused_jobs", existing},
                                     {"jobs", jobs}}));
    }
  }
  const auto outcome = m_store.insertStudy(plan.study, plan.jobs);
  m_jobs.wake();
  HttpResponse response = getStudy(plan.study.id);
  json::value body = json::parse(response.body);
  body.as_object()["created"] = outcome.studyCreated;
  body.as_object()["new_jobs"] = outcome.newJobs;
  body.as_object()["reused_jobs"] = outcome.reusedJobs;
  body.as_object()["requeued_jobs"] = outcome.requeuedJobs;
  const std::string state(body.as_object()["state"].as_string());
  const bool pending = state == "queued" || state == "running";
  response.status = outcome.studyCreated ? (pending ? 202 : 201) : 200;
  response.body = jsonText(body);
  response.headers.emplace_back("Location", "/v1/studies/" + plan.study.id);
  return response;
}

HttpResponse Api::listStudies(const HttpRequest& request) const {
  if (auto bad = rejectUnknownParameters(request, {"limit"})) return *bad;
  int limit = 0;
  if (auto bad = parseLimit(request, limit)) return *bad;
  json::array out;
  for (const auto& s : m_store.studies(limit)) {
    out.push_back(json::object{{"id", s.id}, {"name", s.name}, {"created_at", s.createdAt}});
  }
  return jsonResponse(200, jsonText(json::object{{"studies", out}}));
}

HttpResponse Api::deleteStudy(const std::string& id) const {
  const auto study = m_store.study(id);
  if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  for (const auto& member : m_store.studyMembers(id)) {
    const auto job = m_store.job(member.jobId);
    if (!job || (job->state != JobState::Queued && job->state != JobState::Running)) continue;
    if (m_store.studiesOfJob(job->id).size() > 1) continue;
    return errorResponse(
        409, "not_finished",
        "study " + id + " has unfinished job " + job->id + "; cancel the study first");
  }
  const auto outcome = m_store.deleteStudy(id);
  if (!outcome) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  json::array deleted;
  json::array kept;
  for (const auto& j : outcome->deletedJobs) deleted.emplace_back(j);
  for (const auto& j : outcome->keptJobs) kept.emplace_back(j);
  return jsonResponse(
      200, jsonText(json::object{{"deleted", id}, {"deleted_jobs", deleted}, {"kept_jobs", kept}}));
}

std::map<std::string, schema::JobRecord> Api::jobsOfStudy(const std::string& id) const {
  schema::JobFilter filter;
  filter.studyId = id;
  filter.limit = std::numeric_limits<int>::max();
  std::map<std::string, schema::JobRecord> out;
  for (auto& job : m_store.jobs(filter)) {
    std::string key = job.id;
    out.emplace(std::move(key), std::move(job));
  }
  return out;
}

HttpResponse Api::getStudy(const std::string& id) const {
  const auto study = m_store.study(id);
  if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  json::array jobs;
  std::map<std::string, int> counts;
  const auto records = jobsOfStudy(id);
  for (const auto& member : m_store.studyMembers(id)) {
    const auto it = records.find(member.jobId);
    if (it == records.end()) continue;
    const schema::JobRecord* job = &it->second;
    const std::string state = schema::jobStateName(job->state);
    ++counts[state];
    jobs.push_back(json::object{{"id", job->id},
                                {"state", state},
                                {"sweep", parseStored(member.sweep)},
                                {"progress", job->progress}});
  }
  json::object countJson;
  for (const char* s : {"queued", "running", "succeeded", "failed", "cancelled"}) {
    countJson[s] = counts[s];
  }
  return jsonResponse(200, jsonText(json::object{{"id", study->id},
                                                 {"name", study->name},
                                                 {"created_at", study->createdAt},
                                                 {"state", summaryState(counts)},
                                                 {"counts", countJson},
                                                 {"spec", parseStored(study->spec)},
                                                 {"jobs", jobs}}));
}

std::vector<Api::StudyGroup> Api::studyGroups(const std::string& id,
                                              std::set<std::string>& groupBy) const {
  std::vector<std::string> order;
  std::map<std::string, StudyGroup> groups;
  const auto records = jobsOfStudy(id);
  for (const auto& member : m_store.studyMembers(id)) {
    const auto it = records.find(member.jobId);
    if (it == records.end()) continue;
    const schema::JobRecord* job = &it->second;
    // a job several series of the study hold is a member of each (membershipsOf)
    std::optional<schema::Statistics> sample;
    bool read = false;
    for (json::object params : membershipsOf(member.sweep)) {
      // a speed-accuracy study's probe job measures the settings; it is not a sample
      if (const auto* series = params.if_contains("series"); series && *series == kProbeSeries)
        continue;
      params.erase("seed");
      for (const auto& [k, v] : params) groupBy.insert(std::string(k));
      const std::string key = schema::canonicalText(params);
      if (!groups.contains(key)) {
        order.push_back(key);
        groups[key].params = params;
      }
      StudyGroup& g = groups[key];
      g.jobs.emplace_back(job->id);
      g.seeds.emplace_back(job->seed);
      ++g.counts[schema::jobStateName(job->state)];
      if (job->state != JobState::Succeeded) continue;
      if (!read) {
        read = true;
        sample = storedSample(m_store, id, job->id);
      }
      if (sample) g.samples.push_back(*sample);
    }
  }
  std::vector<StudyGroup> out;
  for (const auto& key : order) out.push_back(std::move(groups[key]));
  return out;
}

namespace {

/// What tells this daemon's build from another's in the study cache, which outlives it in the
/// store: the engine version and a hash of the running executable (a rebuilt daemon may
/// aggregate or draw differently under the same version).
const std::string& buildIdentity(const std::string& version) {
  static const std::string id = [&] {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return version + ":" +
           (bytes.empty() ? std::string(__DATE__ " " __TIME__) : sha256Hex(bytes).substr(0, 16));
  }();
  return id;
}

}  // namespace

template <class Make>
HttpResponse Api::cachedForStudy(const std::string& id, const std::string& name, Make make) const {
  const std::string stored = m_store.studyFingerprint(id);
  if (stored.empty()) return make();  // no such study: make() says so
  const std::string fingerprint = buildIdentity(m_config.planner.engineVersion) + "|" + stored;
  if (auto hit = m_studyCache.find(id, name, fingerprint)) return std::move(*hit);
  HttpResponse response = make();
  // only what the stored data made: a 409 "not ready" goes once a job succeeds, which changes
  // the fingerprint anyway, but a 500 may be transient (put() keeps only a 200)
  m_studyCache.put(id, name, fingerprint, response);
  return response;
}

std::size_t Api::aggregateEndedStudies(double since) const {
  std::vector<std::string> ids;
  try {
    ids = m_store.studiesWithJobsEndedSince(since);
  } catch (const std::exception& e) {
    logLine(std::string("aggregating the studies of ended jobs: ") + e.what());
    return 0;
  }
  for (const std::string& id : ids) {
    try {
      static_cast<void>(studyResults(id));
    } catch (const std::exception& e) {
      logLine("aggregating study " + id + ": " + e.what());
    }
  }
  return ids.size();
}

HttpResponse Api::studyResults(const std::string& id) const {
  return cachedForStudy(id, "results", [&] { return makeStudyResults(id); });
}

HttpResponse Api::studyPlot(const std::string& id, const std::string& name) const {
  return cachedForStudy(id, "plot " + name, [&] { return makeStudyPlot(id, name); });
}

HttpResponse Api::makeStudyResults(const std::string& id) const {
  const auto study = m_store.study(id);
  if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  std::set<std::string> groupBy;
  std::vector<StudyGroup> groups = studyGroups(id, groupBy);
  json::array out;
  for (StudyGroup& g : groups) {
    const schema::SeedAggregate aggregate = analysis::aggregateSeeds(g.samples);
    json::object counts;
    for (const auto& [state, n] : g.counts) counts[state] = n;
    out.push_back(json::object{{"params", g.params},
                               {"jobs", g.jobs},
                               {"seeds", g.seeds},
                               {"counts", counts},
                               {"samples", static_cast<std::int64_t>(g.samples.size())},
                               {"packing", schema::toJson(aggregate.packing)},
                               {"statistics", schema::toJson(aggregate.statistics)}});
  }
  json::array groupByJson;
  for (const auto& k : groupBy) groupByJson.emplace_back(k);
  json::object body{{"study", study->id},        {"name", study->name},
                    {"kind", studyKind(*study)}, {"group_by", groupByJson},
                    {"aggregated_over", "seed"}, {"groups", out}};
  if (studyKind(*study) == kStudyKindSpeedAccuracy) {
    body["speed_accuracy"] = speedAccuracyJson(speedAccuracyRuns(m_store, id));
    const auto map = storedStabilityMap(m_store, id);  // null until the probe job succeeded
    body["stability"] = map ? schema::stabilityMapToJson(*map) : json::value(nullptr);
  }
  return jsonResponse(200, jsonText(body));
}

namespace {

/// The pictures every study has; drawn on request from the stored job statistics.
const std::vector<std::string> kStudyPlots = {"pfn_small_force"};

}  // namespace

/// The pictures of a speed-accuracy study besides kStudyPlots.
const std::vector<std::string> kSpeedAccuracyPlots = {"speed-accuracy", "stability"};

HttpResponse Api::studyPlotList(const std::string& id) const {
  const auto study = m_store.study(id);
  if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  json::array names;
  for (const auto& n : kStudyPlots) names.emplace_back(n);
  if (studyKind(*study) == kStudyKindSpeedAccuracy) {
    for (const auto& n : kSpeedAccuracyPlots) names.emplace_back(n);
  }
  for (const auto& n : availablePaperFigures(*study)) names.emplace_back(n);
  return jsonResponse(200, jsonText(json::object{{"study", id}, {"plots", names}}));
}

HttpResponse Api::studyReport(const std::string& id, bool html) const {
  return cachedForStudy(id, html ? "report" : "report.json", [&] {
    const auto study = m_store.study(id);
    if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
    return html ? studyReportHtml(m_store, *study) : studyReportJson(m_store, *study);
  });
}

HttpResponse Api::makeStudyPlot(const std::string& id, const std::string& name) const {
  const auto study = m_store.study(id);
  if (!study) return errorResponse(404, "not_found", "no study " + id.substr(0, kIdLength * 2));
  if (studyKind(*study) == kStudyKindSpeedAccuracy &&
      std::find(kSpeedAccuracyPlots.begin(), kSpeedAccuracyPlots.end(), name) !=
          kSpeedAccuracyPlots.end()) {
    return speedAccuracyPlot(*study, name);
  }
  if (analysis::paperFigure(name) != nullptr) return paperFigurePlot(m_store, *study, name);
  if (std::find(kStudyPlots.begin(), kStudyPlots.end(), name) == kStudyPlots.end()) {
    return errorResponse(404, "not_found", "a study has no plot " + name.substr(0, kMaxPlotName));
  }
  std::set<std::string> groupBy;
  std::vector<StudyGroup> groups = studyGroups(id, groupBy);
  // one curve per value of the swept parameter: its value when the study sweeps one number,
  // else the group's index (e.g. law = hooke | hertz)
  const std::string parameter =
      groupBy.size() == 1 ? *groupBy.begin() : (groupBy.empty() ? "study" : "group");
  std::vector<std::pair<double, std::vector<schema::Statistics>>> curves;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    std::vector<schema::Statistics>& samples = groups[g].samples;
    if (samples.empty()) continue;
    double value = static_cast<double>(g);
    if (groupBy.size() == 1 && groups[g].params.is_object()) {
      const json::value* v = groups[g].params.get_object().if_contains(parameter);
      if (v && v->is_number()) value = v->to_number<double>();
    }
    curves.emplace_back(value, std::move(samples));
  }
  if (curves.empty()) {
    return errorResponse(409, "not_ready", "study " + id + " has no succeeded job yet");
  }
  std::string svg;
  try {
    svg = analysis::drawSmallForcePlot(analysis::sweep(parameter, curves));
  } catch (const std::exception& e) {
    logLine("study plot " + id + "/" + name + " failed: " + e.what());
    return errorResponse(500, "internal", "the plot could not be drawn");
  }
  if (svg.empty()) return errorResponse(500, "internal", "the plot could not be drawn");
  HttpResponse response;
  response.contentType = "image/svg+xml";
  response.body = std::move(svg);
  return response;
}

HttpResponse Api::speedAccuracyPlot(const schema::StudyRecord& study,
                                    const std::string& name) const {
  std::string svg;
  if (name == "stability") {
    // drawn by the probe job and stored with its result
    const auto probe = probeJobOf(m_store, study.id);
    const auto stored = probe ? m_store.plot(*probe, "stability") : std::nullopt;
    if (!stored)
      return errorResponse(409, "not_ready", "study " + study.id + " has no stability map yet");
    svg = *stored;
  } else {
    const auto runs = speedAccuracyRuns(m_store, study.id);
    const bool any = std::any_of(runs.begin(), runs.end(),
                                 [](const auto& r) { return std::isfinite(r.wallSeconds); });
    if (!any)
      return errorResponse(409, "not_ready", "study " + study.id + " has no succeeded job yet");
    try {
      svg = analysis::renderSpeedAccuracyChart(runs, "speed against accuracy: " + study.name);
    } catch (const std::exception& e) {
      logLine("plot speed-accuracy failed: " + std::string(e.what()));
    }
  }
  if (svg.empty()) return errorResponse(500, "internal", "the plot could not be drawn");
  HttpResponse response;
  response.contentType = "image/svg+xml";
  response.body = std::move(svg);
  return response;
}

HttpResponse Api::listJobs(const HttpRequest& request) const {
  if (auto bad = rejectUnknownParameters(request, {"state", "study", "limit"})) return *bad;
  schema::JobFilter filter;
  if (auto bad = parseLimit(request, filter.limit)) return *bad;
  if (const auto it = request.query.find("state"); it != request.query.end()) {
    JobState state{};
    if (!schema::parseJobState(it->second, state)) {
      return errorResponse(400, "invalid_parameter",
                           "state must be queued, running, succeeded, failed or cancelled",
                           "state");
    }
    filter.state = state;
  }
  if (const auto it = request.query.find("study"); it != request.query.end()) {
    if (!m_store.study(it->second)) {
      return errorResponse(404, "not_found", "no study " + it->second.substr(0, kIdLength * 2),
                           "study");
    }
    filter.studyId = it->second;
  }
  json::array out;
  const std::string held = m_jobs.queueHeldReason();
  for (const auto& job : m_store.jobs(filter)) {
    out.push_back(jobJson(job, m_store.studiesOfJob(job.id), held));
  }
  return jsonResponse(200, jsonText(json::object{{"jobs", out}}));
}

HttpResponse Api::getJob(const std::string& id) const {
  const auto job = m_store.job(id);
  if (!job) return jobNotFound(id);
  return jsonResponse(200,
                      jsonText(jobJson(*job, m_store.studiesOfJob(id), m_jobs.queueHeldReason())));
}

HttpResponse Api::cancelJob(const std::string& id) const {
  switch (m_jobs.cancel(id)) {
    case CancelOutcome::NotFound:
      return jobNotFound(id);
    case CancelOutcome::AlreadyFinished: {
      const auto job = m_store.job(id);
      return errorResponse(409, "job_finished",
                           "job " + id + " has already ended (" +
                               (job ? schema::jobStateName(job->state) : "?") + ")");
    }
    case CancelOutcome::Cancelled:
      break;
  }
  HttpResponse response = getJob(id);
  response.status = 202;
  return response;
}

HttpResponse Api::jobResults(const std::string& id) const {
  const auto job = m_store.job(id);
  if (!job) return jobNotFound(id);
  if (job->state != JobState::Succeeded) {
    json::object body{
        {"error", json::object{{"code", "not_ready"},
                               {"message", "job " + id + " is " + schema::jobStateName(job->state) +
                                               ", results exist once it succeeds"}}},
        {"state", schema::jobStateName(job->state)}};
    if (!job->error.empty()) body["job_error"] = parseStored(job->error);
    return jsonResponse(409, jsonText(body));
  }
  const auto result = m_store.result(id);
  if (!result) return errorResponse(404, "not_found", "job " + id + " has no stored result");
  json::object stats;
  for (const auto& [name, value] : result->statistics) stats[name] = parseStored(value);
  json::value warnings = parseStored(result->warnings);
  if (!warnings.is_array()) warnings = json::array{};
  return jsonResponse(200, jsonText(json::object{{"job", id},
                                                 {"state", result->state},
                                                 {"params", parseStored(result->params)},
                                                 {"warnings", std::move(warnings)},
                                                 {"packing", parseStored(result->packing)},
                                                 {"run", parseStored(result->run)},
                                                 {"statistics", stats}}));
}

std::optional<HttpResponse> Api::checkTableRequest(const HttpRequest& request,
                                                   const std::string& id, bool particles,
                                                   TableFormat& format, JobRecord& job) const {
  if (auto bad = rejectUnknownParameters(request, {"format"})) return bad;
  if (auto bad = parseFormat(request, particles, format)) return bad;
  auto found = m_store.job(id);
  if (!found) return jobNotFound(id);
  if (found->state != JobState::Succeeded) {
    return errorResponse(409, "not_ready",
                         "job " + id + " is " + schema::jobStateName(found->state));
  }
  job = std::move(*found);
  return std::nullopt;
}

Api::LammpsFrame Api::lammpsFrame(const JobRecord& job, bool countContacts) const {
  const schema::JobSpec spec = schema::jobSpecFromJsonText(job.params);
  schema::Cell cell;
  cell.scene = spec.scene;
  cell.lx = spec.box[0];
  cell.ly = spec.box[1];
  cell.cylinderDiameter = spec.diameter;
  cell.baseZ = 0.0;  // the engine's flat base plane (under a rough base, its backstop)
  LammpsFrame frame;
  double top = cell.baseZ;
  Particle p;
  for (auto cursor = m_store.particles(job.id); cursor->next(p);) {
    ++frame.particles;
    frame.frozen = frame.frozen || p.frozen;
    top = std::max(top, p.position[2] + p.radius);
  }
  if (countContacts) {
    Contact c;
    for (auto cursor = m_store.contacts(job.id); cursor->next(c);) ++frame.contacts;
  }
  frame.box = schema::lammpsBox(cell, cell.baseZ, top);
  if (const auto result = m_store.result(job.id)) {
    const json::value run = parseStored(result->run);
    if (const json::value* steps =
            run.is_object() ? run.as_object().if_contains("steps") : nullptr) {
      if (steps->is_int64()) frame.step = steps->as_int64();
    }
  }
  return frame;
}

HttpResponse Api::jobContacts(const HttpRequest& request, const std::string& id) const {
  TableFormat format = TableFormat::Json;
  JobRecord job;
  if (auto bad = checkTableRequest(request, id, false, format, job)) return *bad;
  HttpResponse response;
  if (format == TableFormat::Lammps) {
    const LammpsFrame frame = lammpsFrame(job, true);
    std::string header;
    schema::appendLammpsDumpHeader(header, frame.box, frame.step, true, frame.contacts);
    std::shared_ptr<schema::ContactCursor> cursor = m_store.contacts(id);
    response.contentType = "text/plain";
    response.stream =
        sequence({textPart(std::move(header)), rowsPart<schema::ContactCursor, Contact>(
                                                   cursor, schema::appendLammpsDumpContact)});
    return response;
  }
  const bool csv = format == TableFormat::Csv;
  std::shared_ptr<schema::ContactCursor> cursor = m_store.contacts(id);
  response.contentType = csv ? "text/csv" : "application/json";
  response.stream = tableProducer<schema::ContactCursor, Contact>(
      cursor, csv, schema::contactCsvHeader(), "{\"job\":\"" + id + "\",\"contacts\":[",
      appendContact);
  return response;
}

HttpResponse Api::jobParticles(const HttpRequest& request, const std::string& id) const {
  TableFormat format = TableFormat::Json;
  JobRecord job;
  if (auto bad = checkTableRequest(request, id, true, format, job)) return *bad;
  HttpResponse response;
  if (format == TableFormat::Lammps || format == TableFormat::LammpsData) {
    const LammpsFrame frame = lammpsFrame(job, false);
    std::string header;
    std::vector<BodyPart> parts;
    if (format == TableFormat::Lammps) {
      schema::appendLammpsDumpHeader(header, frame.box, frame.step, false, frame.particles);
      parts.push_back(textPart(std::move(header)));
      parts.push_back(rowsPart<schema::ParticleCursor, Particle>(m_store.particles(id),
                                                                 schema::appendLammpsDumpAtom));
    } else {
      schema::appendLammpsDataHeader(header, frame.box, frame.particles, frame.frozen);
      parts.push_back(textPart(std::move(header)));
      parts.push_back(rowsPart<schema::ParticleCursor, Particle>(m_store.particles(id),
                                                                 schema::appendLammpsDataAtom));
      std::string between;
      schema::appendLammpsDataVelocitiesHeader(between);
      parts.push_back(textPart(std::move(between)));
      parts.push_back(rowsPart<schema::ParticleCursor, Particle>(m_store.particles(id),
                                                                 schema::appendLammpsDataVelocity));
    }
    response.contentType = "text/plain";
    response.stream = sequence(std::move(parts));
    return response;
  }
  const bool csv = format == TableFormat::Csv;
  std::shared_ptr<schema::ParticleCursor> cursor = m_store.particles(id);
  response.contentType = csv ? "text/csv" : "application/json";
  response.stream = tableProducer<schema::ParticleCursor, Particle>(
      cursor, csv, schema::particleCsvHeader(), "{\"job\":\"" + id + "\",\"particles\":[",
      appendParticle);
  return response;
}

HttpResponse Api::jobPlot(const std::string& id, const std::string& name) const {
  if (!m_store.job(id)) return jobNotFound(id);
  const bool valid = !name.empty() && name.size() <= kMaxPlotName &&
                     std::all_of(name.begin(), name.end(), [](char c) {
                       return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
                     });
  const auto svg = valid ? m_store.plot(id, name) : std::nullopt;
  if (!svg) {
    return errorResponse(404, "not_found",
                         "job " + id + " has no plot " + name.substr(0, kMaxPlotName));
  }
  HttpResponse response;
  response.contentType = "image/svg+xml";
  response.body = *svg;
  return response;
}

HttpResponse Api::jobPlotList(const std::string& id) const {
  if (!m_store.job(id)) return jobNotFound(id);
  json::array names;
  for (const auto& n : m_store.plotNames(id)) names.emplace_back(n);
  return jsonResponse(200, jsonText(json::object{{"job", id}, {"plots", names}}));
}

HttpResponse Api::jobLog(const std::string& id) const {
  const auto job = m_store.job(id);
  if (!job) return jobNotFound(id);
  return serveWorkerLog(m_config.jobRoots, job->id);
}

HttpResponse Api::query(const HttpRequest& request) const {
  if (auto bad = rejectUnknownParameters(request, {"sql"})) return *bad;
  const auto it = request.query.find("sql");
  if (it == request.query.end() || it->second.empty()) {
    return errorResponse(400, "missing_parameter", "the sql parameter is required", "sql");
  }
  const auto outcome = m_store.readOnlyQuery(it->second, m_config.query);
  if (outcome.errorCode == "query_busy") {
    auto busy = errorResponse(503, outcome.errorCode, outcome.errorMessage);
    busy.headers.emplace_back("Retry-After", "1");
    return busy;
  }
  if (!outcome.ok()) {
    const int status = outcome.errorCode == "forbidden_sql" ? 403 : 400;
    return errorResponse(status, outcome.errorCode, outcome.errorMessage, "sql");
  }
  json::array columns;
  for (const auto& c : outcome.columns) columns.emplace_back(c);
  std::string body = "{\"columns\":" + jsonText(columns) + ",\"rows\":" + outcome.rowsJson +
                     ",\"row_count\":" + std::to_string(outcome.rowCount) +
                     ",\"truncated\":" + (outcome.truncated ? "true" : "false") + "}";
  return jsonResponse(200, std::move(body));
}

HttpResponse Api::health() const {
  return jsonResponse(200,
                      jsonText(json::object{
                          {"status", "ok"},
                          {"version", m_config.version},
                          {"engine_version", m_config.planner.engineVersion},
                          {"schema_version", m_store.schemaVersion()},
                          {"workers_running", static_cast<std::int64_t>(m_jobs.runningCount())}}));
}

HttpResponse Api::metrics() const {
  std::string text = m_metrics.render();
  const auto counts = m_store.jobCounts();
  text += "# HELP granular_jobs Jobs by state.\n# TYPE granular_jobs gauge\n";
  for (const auto& [state, n] : counts) {
    text += "granular_jobs{state=\"" + std::string(schema::jobStateName(state)) + "\"} " +
            std::to_string(n) + "\n";
  }
  text +=
      "# HELP granular_queue_depth Jobs waiting for a worker.\n"
      "# TYPE granular_queue_depth gauge\ngranular_queue_depth " +
      std::to_string(counts.at(JobState::Queued)) + "\n";
  text +=
      "# HELP granular_workers_running Worker processes running now.\n"
      "# TYPE granular_workers_running gauge\ngranular_workers_running " +
      std::to_string(m_jobs.runningCount()) + "\n";
  HttpResponse response;
  response.contentType = "text/plain; version=0.0.4";
  response.body = std::move(text);
  return response;
}

}  // namespace granular::server
