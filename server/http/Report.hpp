#pragma once
/// The study-level reproduction of the paper: a study of several series read from the store as
/// analysis::ReproductionData, its figures (GET /v1/studies/{id}/plots/figN.svg) and the report
/// that sets every number and claim of the paper beside ours (GET /v1/studies/{id}/report.json
/// and /report, a self-contained HTML page). Handlers read the store and draw in memory.

#include <boost/json/object.hpp>
#include <optional>
#include <string>
#include <vector>

#include "HttpTypes.hpp"
#include "granular/analysis/Reproduction.hpp"
#include "granular/schema/Statistics.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// The memberships that one stored study-job record stands for: the record itself (without its
/// "also" list) and each entry of "also" (a job that several series of the study hold). Not an
/// object: one empty membership.
std::vector<boost::json::object> membershipsOf(const std::string& sweepText);

/// A succeeded job's stored packing and statistics blocks as a typed sample, read by the
/// registered JSON readers; nullopt (and a log line) when there is no result or it is not
/// readable.
std::optional<schema::Statistics> storedSample(schema::Store& store, const std::string& studyId,
                                               const std::string& jobId);

/// The series names a stored study spec declares, in order (empty for a plain sweep).
std::vector<std::string> studySeriesNames(const schema::StudyRecord& study);

/// The study's series read from the store. withForces: also the contact forces of the largest
/// flat-base point's jobs (Fig. 13's claim; reads their contacts).
analysis::ReproductionData reproductionData(schema::Store& store, const schema::StudyRecord& study,
                                            bool withForces);

/// The names of the paper's figures the study has the series for ("fig1", ...).
std::vector<std::string> availablePaperFigures(const schema::StudyRecord& study);

/// GET /v1/studies/{id}/plots/figN.svg: 404 for a name that is no figure of the paper (or the
/// schematic fig10), 409 `missing_series` naming the series the study lacks, else the SVG.
HttpResponse paperFigurePlot(schema::Store& store, const schema::StudyRecord& study,
                             const std::string& name);

/// The report as JSON: the series and their points, every figure (its SVG, or why not) and
/// every claim of the paper with ours, the verdict and the sentence.
boost::json::object reportJson(schema::Store& store, const schema::StudyRecord& study);

/// GET /v1/studies/{id}/report.json.
HttpResponse studyReportJson(schema::Store& store, const schema::StudyRecord& study);

/// GET /v1/studies/{id}/report: the same as one self-contained HTML page (inline SVGs and
/// style, no scripts, no links).
HttpResponse studyReportHtml(schema::Store& store, const schema::StudyRecord& study);

}  // namespace granular::server
