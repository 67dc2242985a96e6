#include "Report.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "common/Log.hpp"
#include "granular/schema/CanonicalJson.hpp"
#include "granular/schema/NumberText.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace granular::server {

namespace json = boost::json;
using analysis::ReproductionData;
using analysis::SeriesPoint;

namespace {

json::value parse(const std::string& text) {
  if (text.empty()) return nullptr;
  boost::system::error_code ec;
  json::value v = json::parse(text, ec);
  return ec ? json::value(nullptr) : v;
}

json::value number(double x) { return std::isfinite(x) ? json::value(x) : json::value(nullptr); }

std::string numberText(double x) { return schema::formatNumber(x); }

/// Ours in the claims table: four significant digits, as the verdict's sentence has them (the
/// JSON keeps every digit).
std::string shortText(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", x);
  return buffer;
}

/// The scene of a job in words, from its canonical params: "hooke rough 20x20, N = 20000"
/// ("flat" for periodic-flat, "cylinder D = 20").
std::string sceneWords(const json::value& params) {
  if (!params.is_object()) return "";
  const json::object& p = params.get_object();
  auto text = [&](const char* key) {
    const json::value* v = p.if_contains(key);
    return v && v->is_string() ? std::string(v->get_string()) : std::string();
  };
  auto num = [&](const char* key) {
    const json::value* v = p.if_contains(key);
    return v && v->is_number() ? numberText(v->to_number<double>()) : std::string("?");
  };
  const std::string scene = text("scene");
  std::string out = text("law") + " ";
  if (scene == "cylinder") {
    out += "cylinder D = " + num("diameter");
  } else {
    out += scene == "periodic-flat" ? "flat" : "rough";
    if (const json::value* box = p.if_contains("box");
        box && box->is_array() && box->get_array().size() == 2) {
      out += " " + numberText(box->get_array()[0].to_number<double>()) + "x" +
             numberText(box->get_array()[1].to_number<double>());
    }
  }
  return out + ", N = " + num("n");
}

std::string seriesNameOf(const json::object& membership) {
  const json::value* s = membership.if_contains("series");
  return s && s->is_string() ? std::string(s->get_string()) : std::string();
}

std::string htmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::vector<json::object> membershipsOf(const std::string& sweepText) {
  json::value v = parse(sweepText);
  if (!v.is_object()) return {json::object{}};
  json::object first = v.get_object();
  std::vector<json::object> out;
  json::value also = nullptr;
  if (first.contains("also")) {
    also = first.at("also");
    first.erase("also");
  }
  out.push_back(std::move(first));
  if (also.is_array()) {
    for (const json::value& m : also.get_array())
      if (m.is_object()) out.push_back(m.get_object());
  }
  return out;
}

std::optional<schema::Statistics> storedSample(schema::Store& store, const std::string& studyId,
                                               const std::string& jobId) {
  const auto result = store.result(jobId);
  if (!result) return std::nullopt;
  json::object stats;
  for (const auto& [name, value] : result->statistics) stats[name] = parse(value);
  try {
    return schema::statisticsFromJson(
        json::object{{"packing", parse(result->packing)}, {"statistics", std::move(stats)}});
  } catch (const std::invalid_argument& e) {
    logLine("study " + studyId + ": the results of job " + jobId +
            " are not readable: " + e.what());
    return std::nullopt;
  }
}

std::vector<std::string> studySeriesNames(const schema::StudyRecord& study) {
  std::vector<std::string> names;
  const json::value spec = parse(study.spec);
  const json::value* series = spec.is_object() ? spec.get_object().if_contains("series") : nullptr;
  if (series == nullptr || !series->is_array()) return names;
  for (const json::value& s : series->get_array()) {
    const json::value* name = s.is_object() ? s.get_object().if_contains("name") : nullptr;
    if (name && name->is_string()) names.emplace_back(name->get_string());
  }
  return names;
}

ReproductionData reproductionData(schema::Store& store, const schema::StudyRecord& study,
                                  bool withForces) {
  ReproductionData data;
  data.studyId = study.id;
  data.studyName = study.name;
  // points by series, keyed by the canonical membership without the seed
  std::map<std::string, std::map<std::string, SeriesPoint>> points;
  std::map<std::string, std::vector<std::string>> order;
  std::map<std::string, std::optional<schema::Statistics>> samples;
  std::map<std::string, schema::JobRecord> jobs;
  for (const schema::StudyMember& member : store.studyMembers(study.id)) {
    const auto job = store.job(member.jobId);
    if (!job) continue;
    jobs[job->id] = *job;
    for (json::object membership : membershipsOf(member.sweep)) {
      const std::string series = seriesNameOf(membership);
      if (series.empty()) continue;
      membership.erase("seed");
      const std::string key = schema::canonicalText(membership);
      auto& byKey = points[series];
      if (!byKey.contains(key)) {
        order[series].push_back(key);
        SeriesPoint p;
        std::string label;
        for (const auto& [k, v] : membership) {
          if (k == "series" || !v.is_number()) continue;
          p.values[std::string(k)] = v.to_number<double>();
          label += (label.empty() ? "" : ", ") + std::string(k) + " = " +
                   numberText(v.to_number<double>());
        }
        p.label = series + (label.empty() ? "" : ": " + label);
        p.scene = sceneWords(parse(job->params));
        byKey[key] = std::move(p);
      }
      SeriesPoint& p = byKey[key];
      ++p.jobs;
      p.jobIds.push_back(job->id);
      if (job->state == schema::JobState::Failed || job->state == schema::JobState::Cancelled) {
        ++p.failed;
      } else if (job->state != schema::JobState::Succeeded) {
        ++p.pending;
      } else {
        if (!samples.contains(job->id)) samples[job->id] = storedSample(store, study.id, job->id);
        if (samples[job->id]) p.samples.push_back(*samples[job->id]);
      }
    }
  }
  for (auto& [series, keys] : order) {
    std::vector<SeriesPoint>& out = data.series[series];
    for (const std::string& key : keys) out.push_back(std::move(points[series][key]));
    std::stable_sort(out.begin(), out.end(), [](const SeriesPoint& a, const SeriesPoint& b) {
      if (a.values.empty() || b.values.empty()) return false;
      return a.values.begin()->second < b.values.begin()->second;
    });
  }
  // Fig. 13: the largest flat-base point's pictures and forces
  const auto flat = data.series.find(analysis::kSeriesFlat);
  if (flat == data.series.end() || flat->second.empty()) return data;
  const SeriesPoint* largest = &flat->second.front();
  for (const SeriesPoint& p : flat->second) {
    const auto a = p.values.find("n"), b = largest->values.find("n");
    if (a != p.values.end() && b != largest->values.end() && a->second > b->second) largest = &p;
  }
  for (const std::string& id : largest->jobIds) {
    if (jobs[id].state != schema::JobState::Succeeded) continue;
    if (data.networkJob.empty()) {
      const auto absolute = store.plot(id, "force_network_absolute");
      const auto normalised = store.plot(id, "force_network");
      if (absolute && normalised) {
        data.networkJob = id;
        data.networkAbsoluteSvg = *absolute;
        data.networkNormalisedSvg = *normalised;
      }
    }
    if (!withForces) continue;
    const auto result = store.result(id);
    if (!result) continue;
    const json::value packing = parse(result->packing);
    const json::value* height =
        packing.is_object() ? packing.get_object().if_contains("height") : nullptr;
    if (height == nullptr || !height->is_number()) continue;
    analysis::ForceDepthSample sample;
    sample.zBase = 0.0;  // the engine's flat base plane
    sample.zTop = height->to_number<double>();
    schema::Contact c;
    for (auto cursor = store.contacts(id); cursor->next(c);) {
      if (c.kind == schema::ContactKind::ParticleWall) continue;
      sample.z.push_back(c.point[2]);
      sample.fn.push_back(std::sqrt(c.normalForce[0] * c.normalForce[0] +
                                    c.normalForce[1] * c.normalForce[1] +
                                    c.normalForce[2] * c.normalForce[2]));
    }
    data.flatForces.push_back(std::move(sample));
  }
  return data;
}

std::vector<std::string> availablePaperFigures(const schema::StudyRecord& study) {
  const std::vector<std::string> names = studySeriesNames(study);
  std::vector<std::string> out;
  for (const analysis::PaperFigure& f : analysis::paperFigures())
    if (analysis::hasSeriesFor(f, names)) out.emplace_back(f.name);
  return out;
}

namespace {

/// The series a figure needs that the study lacks, as "a, b".
std::string missingSeriesOf(const analysis::PaperFigure& figure,
                            const std::vector<std::string>& names) {
  std::string out;
  for (const char* s : figure.series) {
    if (std::find(names.begin(), names.end(), s) != names.end()) continue;
    out += (out.empty() ? "" : ", ") + std::string(s);
  }
  return out;
}

}  // namespace

HttpResponse paperFigurePlot(schema::Store& store, const schema::StudyRecord& study,
                             const std::string& name) {
  const analysis::PaperFigure* figure = analysis::paperFigure(name);
  if (figure == nullptr) {
    return errorResponse(404, "not_found", "a study has no plot " + name.substr(0, 64));
  }
  const std::vector<std::string> names = studySeriesNames(study);
  if (!analysis::hasSeriesFor(*figure, names)) {
    return errorResponse(409, "missing_series",
                         "study " + study.id + " has no series " + missingSeriesOf(*figure, names) +
                             " (Fig. " + std::to_string(figure->number) +
                             " needs them; see docs/reproduction.md)");
  }
  std::string svg;
  try {
    svg = analysis::drawPaperFigure(name, reproductionData(store, study, false));
  } catch (const std::exception& e) {
    logLine("study plot " + study.id + "/" + name + " failed: " + e.what());
  }
  if (svg.empty()) return errorResponse(500, "internal", "the plot could not be drawn");
  HttpResponse response;
  response.contentType = "image/svg+xml";
  response.body = std::move(svg);
  return response;
}

json::object reportJson(schema::Store& store, const schema::StudyRecord& study) {
  const ReproductionData data = reproductionData(store, study, true);
  const std::vector<std::string> names = studySeriesNames(study);
  json::array series;
  for (const auto& [name, points] : data.series) {
    json::array out;
    for (const SeriesPoint& p : points) {
      json::object values;
      for (const auto& [k, v] : p.values) values[k] = v;
      json::array ids;
      for (const auto& id : p.jobIds) ids.emplace_back(id);
      out.push_back(json::object{{"label", p.label},
                                 {"scene", p.scene},
                                 {"values", values},
                                 {"jobs", ids},
                                 {"succeeded", static_cast<std::int64_t>(p.samples.size())},
                                 {"failed", static_cast<std::int64_t>(p.failed)},
                                 {"pending", static_cast<std::int64_t>(p.pending)}});
    }
    series.push_back(json::object{{"name", name}, {"points", out}});
  }
  const std::vector<analysis::ClaimResult> results = analysis::evaluateClaims(data);
  json::array claims;
  std::map<int, json::array> claimsOfFigure;
  std::map<std::string, std::int64_t> summary{{"agrees", 0}, {"differs", 0}, {"not_computed", 0}};
  for (const analysis::ClaimResult& r : results) {
    const analysis::PaperClaim& c = *r.claim;
    const std::string verdict = analysis::verdictName(r.judgement.verdict);
    ++summary[verdict];
    claimsOfFigure[c.figure].emplace_back(c.id);
    json::object paper{{"value", number(c.value)},
                       {"tolerance", number(c.tolerance)},
                       {"tolerance_note", c.toleranceNote}};
    if (c.kind == analysis::ClaimKind::Range) paper["upper"] = number(c.upper);
    claims.push_back(json::object{
        {"id", c.id},
        {"figure", c.figure},
        {"source", c.source},
        {"words", c.words},
        {"kind", analysis::claimKindName(c.kind)},
        {"paper", paper},
        {"measure", c.measure},
        {"ours", json::object{{"mean", number(r.ours.mean)},
                              {"standard_error", number(r.ours.standardError)},
                              {"seeds", static_cast<std::int64_t>(r.ours.seeds)}}},
        {"verdict", verdict},
        {"deviation_se", number(r.judgement.deviationSe)},
        {"margin", number(r.judgement.margin)},
        {"reason", r.ours.reason.empty() ? json::value(nullptr) : json::value(r.ours.reason)},
        {"sentence", r.sentence}});
  }
  json::array figures;
  auto figureEntry = [&](int number, const std::string& name, const std::string& title) {
    json::object f{{"name", name}, {"number", number}, {"title", title}};
    f["claims"] = claimsOfFigure[number];
    return f;
  };
  figures.push_back(figureEntry(0, "sec2", "the packings (Sec. II)"));
  figures.back().as_object()["svg"] = nullptr;
  figures.back().as_object()["reason"] = "no figure: the claims on the packings of Sec. II";
  for (const analysis::PaperFigure& f : analysis::paperFigures()) {
    if (f.number == 11) {  // the schematic sits between 9 and 11
      json::value schematic = figureEntry(10, "fig10", "schematic of a sub-network's neighbours");
      schematic.as_object()["svg"] = nullptr;
      schematic.as_object()["reason"] = "a schematic in the paper, no data";
      figures.push_back(schematic);
    }
    json::value entry = figureEntry(f.number, f.name, f.title);
    if (!analysis::hasSeriesFor(f, names)) {
      entry.as_object()["svg"] = nullptr;
      entry.as_object()["reason"] = "the study has no series " + missingSeriesOf(f, names);
    } else {
      std::string svg;
      try {
        svg = analysis::drawPaperFigure(f.name, data);
      } catch (const std::exception& e) {
        logLine("report " + study.id + ": " + f.name + " failed: " + e.what());
      }
      entry.as_object()["svg"] = svg.empty() ? json::value(nullptr) : json::value(svg);
      entry.as_object()["reason"] =
          svg.empty() ? json::value("the plot could not be drawn") : json::value(nullptr);
    }
    figures.push_back(entry);
  }
  json::object summaryJson;
  for (const auto& [k, v] : summary) summaryJson[k] = v;
  return json::object{{"study", study.id},
                      {"name", study.name},
                      {"paper",
                       "L. E. Silbert, G. S. Grest and J. W. Landry, Statistics of the contact "
                       "network in frictional and frictionless granular packings (2002)"},
                      {"series", series},
                      {"figures", figures},
                      {"claims", claims},
                      {"summary", summaryJson}};
}

HttpResponse studyReportJson(schema::Store& store, const schema::StudyRecord& study) {
  return jsonResponse(200, schema::jsonText(reportJson(store, study)));
}

HttpResponse studyReportHtml(schema::Store& store, const schema::StudyRecord& study) {
  const json::object report = reportJson(store, study);
  auto str = [](const json::value& v) {
    return v.is_string() ? std::string(v.get_string()) : std::string();
  };
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
      "Reproduction of Silbert, Grest &amp; Landry 2002: " +
      htmlEscape(study.name) +
      "</title>\n<style>\n"
      "body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}\n"
      "table{border-collapse:collapse;margin:1em 0;font-size:90%}\n"
      "td,th{border:1px solid #bbb;padding:4px 6px;vertical-align:top;text-align:left}\n"
      ".agrees{background:#e3f5e1}.differs{background:#fbe3e1}.not_computed{background:#eee}\n"
      ".figure svg{max-width:100%;height:auto}\nsection{margin-bottom:3em}\n"
      "</style>\n</head>\n<body>\n<h1>Reproduction of Silbert, Grest &amp; Landry 2002</h1>\n<p>"
      "Study <code>" +
      htmlEscape(study.id) + "</code> (" + htmlEscape(study.name) +
      "). Every figure of the paper redrawn from the study's series, and beside it every number "
      "and claim the paper states about it, with ours (the mean over seeds and its standard "
      "error) and the verdict computed from the data.</p>\n";
  const json::object& summary = report.at("summary").as_object();
  html += "<p>Verdicts: " + std::to_string(summary.at("agrees").as_int64()) + " agree, " +
          std::to_string(summary.at("differs").as_int64()) + " differ, " +
          std::to_string(summary.at("not_computed").as_int64()) + " not computed.</p>\n";
  html +=
      "<h2>Series</h2>\n<table><tr><th>series</th><th>point</th><th>scene</th>"
      "<th>succeeded</th><th>failed</th><th>pending</th></tr>\n";
  for (const json::value& s : report.at("series").as_array()) {
    for (const json::value& p : s.at("points").as_array()) {
      html += "<tr><td>" + htmlEscape(str(s.at("name"))) + "</td><td>" +
              htmlEscape(str(p.at("label"))) + "</td><td>" + htmlEscape(str(p.at("scene"))) +
              "</td><td>" + std::to_string(p.at("succeeded").as_int64()) + "</td><td>" +
              std::to_string(p.at("failed").as_int64()) + "</td><td>" +
              std::to_string(p.at("pending").as_int64()) + "</td></tr>\n";
    }
  }
  html += "</table>\n";
  std::map<std::string, const json::object*> claims;
  for (const json::value& c : report.at("claims").as_array())
    claims[str(c.at("id"))] = &c.as_object();
  for (const json::value& fv : report.at("figures").as_array()) {
    const json::object& f = fv.as_object();
    const std::int64_t n = f.at("number").as_int64();
    html += "<section id=\"" + htmlEscape(str(f.at("name"))) + "\">\n<h2>" +
            (n == 0 ? std::string("Sec. II") : "Fig. " + std::to_string(n)) + ": " +
            htmlEscape(str(f.at("title"))) + "</h2>\n";
    if (f.at("svg").is_string()) {
      html += "<div class=\"figure\">" +
              analysis::embeddableSvg(str(f.at("svg")), str(f.at("name"))) + "</div>\n";
    } else {
      html += "<p><em>" + htmlEscape(str(f.at("reason"))) + "</em></p>\n";
    }
    if (!f.at("claims").as_array().empty()) {
      html +=
          "<table><tr><th>the paper says</th><th>where</th><th>paper</th><th>ours</th>"
          "<th>measured as</th><th>verdict</th></tr>\n";
      for (const json::value& id : f.at("claims").as_array()) {
        const json::object& c = *claims.at(str(id));
        const json::object& paper = c.at("paper").as_object();
        const json::object& ours = c.at("ours").as_object();
        std::string paperText;
        const std::string kind = str(c.at("kind"));
        const std::string value =
            paper.at("value").is_double() ? numberText(paper.at("value").as_double()) : "?";
        if (kind == "greater") paperText = "&gt; " + value;
        if (kind == "less") paperText = "&lt; " + value;
        if (kind == "value") paperText = value;
        if (kind == "range")
          paperText = value + " to " + numberText(paper.at("upper").to_number<double>());
        paperText +=
            "<br><small>tolerance: " + htmlEscape(str(paper.at("tolerance_note"))) + "</small>";
        std::string oursText = "&ndash;";
        if (ours.at("mean").is_double()) {
          oursText = shortText(ours.at("mean").as_double());
          if (ours.at("standard_error").is_double())
            oursText += " &plusmn; " + shortText(ours.at("standard_error").as_double());
          oursText += " <small>(" + std::to_string(ours.at("seeds").as_int64()) + " seeds)</small>";
        }
        const std::string verdict = str(c.at("verdict"));
        html += "<tr class=\"" + verdict + "\"><td>&ldquo;" + htmlEscape(str(c.at("words"))) +
                "&rdquo;</td><td>" + htmlEscape(str(c.at("source"))) + "</td><td>" + paperText +
                "</td><td>" + oursText + "</td><td>" + htmlEscape(str(c.at("measure"))) +
                "</td><td><b>" + verdict + "</b><br>" + htmlEscape(str(c.at("sentence"))) +
                "</td></tr>\n";
      }
      html += "</table>\n";
    }
    html += "</section>\n";
  }
  html += "</body>\n</html>\n";
  HttpResponse response;
  response.contentType = "text/html; charset=utf-8";
  response.body = std::move(html);
  return response;
}

}  // namespace granular::server
