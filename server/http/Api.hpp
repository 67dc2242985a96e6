#pragma once
/// granulard's HTTP API as a route table over typed handlers. No sockets here: `handle` is a
/// function from request to response (plus the route name for metrics).

#include <boost/json.hpp>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "Access.hpp"
#include "HttpTypes.hpp"
#include "Router.hpp"
#include "StudyCache.hpp"
#include "common/Metrics.hpp"
#include "granular/schema/LammpsFormat.hpp"
#include "granular/schema/Statistics.hpp"
#include "granular/schema/Store.hpp"
#include "jobs/JobManager.hpp"
#include "jobs/StudyPlanner.hpp"

namespace granular::server {

/// ?format= of GET /v1/jobs/{id}/contacts and /particles (lammps-data: the particles only).
enum class TableFormat { Json, Csv, Lammps, LammpsData };

/// Settings of the API.
struct ApiConfig {
  std::string token;  ///< bearer token; empty: no authentication
  /// The listen address, the allowed hosts and the quotas (its token is `token` above).
  AccessConfig access;
  PlannerConfig planner;
  schema::QueryLimits query;
  std::string version;  ///< daemon version, reported by /healthz
  /// The dashboard's files, served at / and /web/{name} without a token; empty: none.
  std::filesystem::path webRoot;
  /// Directories holding the job directories (<root>/<id>/), searched for a job's worker log.
  std::vector<std::filesystem::path> jobRoots;
};

/// The route table and its handlers.
class Api {
 public:
  /// Rows of contacts or particles per streamed piece.
  static constexpr int kRowsPerChunk = 2000;
  /// Largest `limit` of a listing.
  static constexpr int kMaxListLimit = 10000;

  Api(schema::Store& store, JobManager& jobs, Metrics& metrics, ApiConfig config);

  /// Checks (Host, Origin, token: checkAccess), routes and handles one request; never throws
  /// (internal errors become 500).
  HttpResponse handle(const HttpRequest& request, std::string& route) const;

  /// Aggregates the results of every study with a job that ended at or after `since` [s since
  /// the epoch] into the study cache (a study whose cached aggregate is current costs a
  /// lookup), so that the first GET of its results after a job's end is served from the cache.
  /// Returns the studies visited. granulard calls it every second; never throws.
  std::size_t aggregateEndedStudies(double since) const;

  /// The routes this API serves (method and pattern), in the router's order.
  std::vector<RouteName> routes() const { return m_router.routes(); }
  /// The address actually bound (port 0 is known only then), for the Host and Origin checks.
  /// Call before serving.
  void setListenAddress(const std::string& host, std::uint16_t port);

 private:
  HttpResponse postStudy(const HttpRequest& request) const;
  /// POST /v1/studies[?dry_run=1]: plans and validates the whole spec (the analysis block
  /// with the worker's parser); a dry run answers the plan without storing or queueing it.
  HttpResponse listStudies(const HttpRequest& request) const;
  /// DELETE /v1/studies/{id}: the study and those of its jobs no other study uses; 409 while
  /// such a job is queued or running.
  HttpResponse deleteStudy(const std::string& id) const;
  /// GET /v1/jobs/{id}/log: the worker's log (stderr) of a local job, as text/plain.
  HttpResponse jobLog(const std::string& id) const;
  HttpResponse getStudy(const std::string& id) const;
  /// The study's results and plots, served from m_studyCache while its jobs are unchanged.
  /// Every job of the study by id, in one query.
  std::map<std::string, schema::JobRecord> jobsOfStudy(const std::string& id) const;
  HttpResponse studyResults(const std::string& id) const;
  HttpResponse makeStudyResults(const std::string& id) const;
  HttpResponse listJobs(const HttpRequest& request) const;
  HttpResponse getJob(const std::string& id) const;
  HttpResponse cancelJob(const std::string& id) const;
  HttpResponse jobResults(const std::string& id) const;
  /// The jobs of a study grouped by their non-seed sweep values (in submission order), with
  /// the typed results of the succeeded ones, read from their stored packing and statistics
  /// blocks by the registered JSON readers.
  struct StudyGroup {
    boost::json::value params;
    boost::json::array jobs;
    boost::json::array seeds;
    std::vector<schema::Statistics> samples;
    std::map<std::string, int> counts;
  };
  std::vector<StudyGroup> studyGroups(const std::string& id, std::set<std::string>& groupBy) const;
  /// GET /v1/studies/{id}/plots and /v1/studies/{id}/plots/{name}.svg: pictures drawn from
  /// the aggregate over seeds (pfn_small_force: P(f_n) at small f across the swept parameter).
  HttpResponse studyPlotList(const std::string& id) const;
  HttpResponse studyPlot(const std::string& id, const std::string& name) const;
  HttpResponse makeStudyPlot(const std::string& id, const std::string& name) const;
  /// make() under key, or the response it made before at the study's current fingerprint.
  template <class Make>
  HttpResponse cachedForStudy(const std::string& id, const std::string& name, Make make) const;
  /// GET /v1/studies/{id}/report.json and /report (html): the paper's figures and claims
  /// beside ours (Report.hpp).
  HttpResponse studyReport(const std::string& id, bool html) const;
  /// A speed-accuracy study's "stability" (the probe job's stored picture) or "speed-accuracy"
  /// (drawn in memory from the stored runs); 409 until there is something to draw.
  HttpResponse speedAccuracyPlot(const schema::StudyRecord& study, const std::string& name) const;

  /// The checks a table download shares: known parameters, the format, a succeeded job.
  /// Returns the error response, or nothing (and sets format and job) when the table can be
  /// streamed.
  std::optional<HttpResponse> checkTableRequest(const HttpRequest& request, const std::string& id,
                                                bool particles, TableFormat& format,
                                                schema::JobRecord& job) const;
  /// What a LAMMPS file of a succeeded job's packing declares before its first row: the box
  /// (the job's cell, from the base plane to the highest particle top), the counts and the
  /// step (the run's steps). Reads the particles once (and the contacts with countContacts).
  struct LammpsFrame {
    schema::LammpsBox box;
    std::size_t particles = 0, contacts = 0;
    bool frozen = false;
    std::int64_t step = 0;
  };
  LammpsFrame lammpsFrame(const schema::JobRecord& job, bool countContacts) const;
  HttpResponse jobContacts(const HttpRequest& request, const std::string& id) const;
  HttpResponse jobParticles(const HttpRequest& request, const std::string& id) const;
  HttpResponse jobPlot(const std::string& id, const std::string& name) const;
  HttpResponse jobPlotList(const std::string& id) const;
  /// GET /v1/jobs/{id}/log: the tail of the worker's stderr log (text/plain).
  HttpResponse query(const HttpRequest& request) const;
  HttpResponse health() const;
  HttpResponse metrics() const;

  schema::Store& m_store;
  JobManager& m_jobs;
  Metrics& m_metrics;
  ApiConfig m_config;
  Router m_router;
  mutable StudyCache m_studyCache;
  /// Held from the quota check of a submission to its insertion, so that two submissions
  /// cannot both pass against the same queue.
  mutable std::mutex m_submitMutex;
};

}  // namespace granular::server
