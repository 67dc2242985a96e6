#include "SpeedAccuracy.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cmath>
#include <map>

#include "StudyPlanner.hpp"
#include "granular/schema/SpeedAccuracyJson.hpp"

namespace granular::server {

namespace json = boost::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json::value parse(const std::string& text) {
  if (text.empty()) return nullptr;
  boost::system::error_code ec;
  json::value v = json::parse(text, ec);
  return ec ? json::value(nullptr) : v;
}

double numberAt(const json::value& v, std::initializer_list<const char*> path) {
  const json::value* at = &v;
  for (const char* key : path) {
    if (!at->is_object()) return kNaN;
    at = at->get_object().if_contains(key);
    if (at == nullptr) return kNaN;
  }
  return at->is_number() ? at->to_number<double>() : kNaN;
}

std::vector<double> numbersAt(const json::value& v, const char* block, const char* key) {
  std::vector<double> out;
  if (!v.is_object()) return out;
  const json::value* b = v.get_object().if_contains(block);
  if (b == nullptr || !b->is_object()) return out;
  const json::value* a = b->get_object().if_contains(key);
  if (a == nullptr || !a->is_array()) return out;
  for (const auto& e : a->get_array()) out.push_back(e.is_number() ? e.to_number<double>() : kNaN);
  return out;
}

json::value number(double v) { return std::isfinite(v) ? json::value(v) : json::value(nullptr); }

int seriesOrder(const std::string& s) {
  return s == "reference" ? 0 : s == "dt" ? 1 : s == "seed" ? 2 : 3;
}

std::string seriesOf(const schema::StudyMember& member) {
  const json::value sweep = parse(member.sweep);
  const json::value* s = sweep.is_object() ? sweep.get_object().if_contains("series") : nullptr;
  return s != nullptr && s->is_string() ? std::string(s->get_string()) : std::string();
}

/// One stored statistic of a succeeded job, parsed; null if absent.
json::value storedStatistic(schema::Store& store, const std::string& jobId,
                            const std::string& name) {
  const auto job = store.job(jobId);
  if (!job || job->state != schema::JobState::Succeeded) return nullptr;
  const auto result = store.result(jobId);
  if (!result) return nullptr;
  for (const auto& [key, text] : result->statistics) {
    if (key == name) return parse(text);
  }
  return nullptr;
}

/// The probe's restitution of one setting: its mean over the contact phases (NaN if none) and
/// the phases (empty when the mean is not finite), exact as the probe measured them.
struct ProbedRestitution {
  double restitution = kNaN;
  std::vector<double> phases;
};

ProbedRestitution probedRestitution(const json::value& block, const std::string& jobId) {
  ProbedRestitution out;
  const json::value* jobs = block.is_object() ? block.get_object().if_contains("jobs") : nullptr;
  const json::value* entry =
      jobs && jobs->is_object() ? jobs->get_object().if_contains(jobId) : nullptr;
  if (entry == nullptr || !entry->is_object()) return out;
  const json::object& e = entry->get_object();
  try {
    if (const json::value* r = e.if_contains("restitution")) {
      out.restitution = schema::exactNumberFrom(*r, "restitution");
    }
    if (const json::value* p = e.if_contains("phases");
        p && p->is_array() && std::isfinite(out.restitution)) {
      for (const auto& v : p->get_array())
        out.phases.push_back(schema::exactNumberFrom(v, "phases[]"));
    }
  } catch (const std::invalid_argument&) {
    return {};
  }
  return out;
}

}  // namespace

double ksDistance(const std::vector<double>& fa, const std::vector<double>& pa,
                  const std::vector<double>& fb, const std::vector<double>& pb) {
  std::map<double, std::pair<double, double>> bins;  // f -> (p_a, p_b)
  double ta = 0.0, tb = 0.0;
  for (std::size_t k = 0; k < fa.size() && k < pa.size(); ++k) {
    if (std::isfinite(pa[k])) bins[fa[k]].first += pa[k], ta += pa[k];
  }
  for (std::size_t k = 0; k < fb.size() && k < pb.size(); ++k) {
    if (std::isfinite(pb[k])) bins[fb[k]].second += pb[k], tb += pb[k];
  }
  if (!(ta > 0.0) || !(tb > 0.0)) return kNaN;
  double ca = 0.0, cb = 0.0, d = 0.0;
  for (const auto& [f, p] : bins) {
    ca += p.first / ta;
    cb += p.second / tb;
    d = std::max(d, std::abs(ca - cb));
  }
  return d;
}

void markParetoFront(std::vector<schema::SpeedAccuracyRun>& runs) {
  for (const std::string& q : schema::speedAccuracyQuantities()) {
    for (auto& r : runs) {
      if (r.series == "reference" || r.series == "seed") continue;
      const auto e = r.errors.find(q);
      if (e == r.errors.end() || !std::isfinite(e->second) || !std::isfinite(r.wallSeconds))
        continue;
      bool dominated = false;
      for (const auto& s : runs) {
        if (&s == &r || s.series == "reference" || s.series == "seed") continue;
        const auto f = s.errors.find(q);
        if (f == s.errors.end() || !std::isfinite(f->second) || !std::isfinite(s.wallSeconds))
          continue;
        if (s.wallSeconds <= r.wallSeconds && f->second <= e->second &&
            (s.wallSeconds < r.wallSeconds || f->second < e->second)) {
          dominated = true;
          break;
        }
      }
      r.pareto[q] = !dominated;
    }
  }
}

std::vector<schema::SpeedAccuracyRun> speedAccuracyRuns(schema::Store& store,
                                                        const std::string& studyId) {
  std::vector<schema::SpeedAccuracyRun> runs;
  std::vector<json::value> pfns;
  std::vector<std::vector<double>> phases;  // restitution per contact phase
  const std::optional<std::string> probe = probeJobOf(store, studyId);
  const json::value probed =
      probe ? storedStatistic(store, *probe, "restitution") : json::value(nullptr);
  for (const auto& member : store.studyMembers(studyId)) {
    if (seriesOf(member) == kProbeSeries) continue;
    const auto job = store.job(member.jobId);
    if (!job) continue;
    const json::value sweep = parse(member.sweep);
    schema::SpeedAccuracyRun r;
    r.job = job->id;
    r.state = schema::jobStateName(job->state);
    if (sweep.is_object()) {
      const auto& o = sweep.get_object();
      if (const auto* s = o.if_contains("series"); s && s->is_string())
        r.series = std::string(s->get_string());
      r.stepsPerCollision = numberAt(sweep, {"steps_per_collision"});
      r.knFactor = o.contains("kn_factor") ? numberAt(sweep, {"kn_factor"}) : 1.0;
      r.dt = numberAt(sweep, {"dt"});
      r.kn = numberAt(sweep, {"kn"});
      r.gammaN = numberAt(sweep, {"gamma_n"});
    }
    const json::value error = parse(job->error);
    if (error.is_object()) {
      if (const auto* m = error.get_object().if_contains("message"); m && m->is_string()) {
        r.diagnostic = std::string(m->get_string());
      }
    }
    // the restitution of a binary collision at this setting, by the probe job (NaN if refused)
    ProbedRestitution p = probedRestitution(probed, job->id);
    r.values["restitution"] = p.restitution;
    phases.push_back(std::move(p.phases));
    json::value pfn;
    if (job->state == schema::JobState::Succeeded) {
      if (const auto result = store.result(job->id)) {
        const json::value packing = parse(result->packing), run = parse(result->run);
        r.wallSeconds = numberAt(run, {"wall_s"});
        r.particleStepsPerSecond = numberAt(run, {"particle_steps_per_s"});
        r.values["phi_bulk"] = numberAt(packing, {"phi_bulk"});
        r.values["z_mean"] = numberAt(packing, {"z_mean"});
        r.values["mean_overlap"] = numberAt(packing, {"mean_overlap"});
        for (const auto& [name, text] : result->statistics) {
          if (name == "pfn") pfn = json::object{{"pfn", parse(text)}};
        }
        r.values["beta"] = numberAt(pfn, {"pfn", "fit", "beta"});
      }
    }
    runs.push_back(std::move(r));
    pfns.push_back(std::move(pfn));
  }
  // order: reference, dt coarse -> fine, kn soft -> stiff
  std::vector<std::size_t> order(runs.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto &x = runs[a], &y = runs[b];
    if (seriesOrder(x.series) != seriesOrder(y.series))
      return seriesOrder(x.series) < seriesOrder(y.series);
    if (x.series == "kn") return x.knFactor < y.knFactor;
    return x.stepsPerCollision < y.stepsPerCollision;
  });
  std::vector<schema::SpeedAccuracyRun> sorted;
  std::vector<json::value> sortedPfn;
  std::vector<std::vector<double>> sortedPhases;
  for (std::size_t k : order) {
    sorted.push_back(std::move(runs[k]));
    sortedPfn.push_back(std::move(pfns[k]));
    sortedPhases.push_back(std::move(phases[k]));
  }
  // errors against the reference
  const auto ref = std::find_if(sorted.begin(), sorted.end(),
                                [](const auto& r) { return r.series == "reference"; });
  if (ref != sorted.end()) {
    const json::value& refPfn = sortedPfn[static_cast<std::size_t>(ref - sorted.begin())];
    for (std::size_t k = 0; k < sorted.size(); ++k) {
      auto& r = sorted[k];
      // restitution: the mean over contact phases of |e_phase / e_reference - 1|, so that a
      // collision's own error counts, not only that of the phase average
      const double eRef = ref->values.at("restitution");
      double sum = 0.0;
      for (double e : sortedPhases[k]) sum += std::abs(e / eRef - 1.0);
      r.errors["restitution"] = sortedPhases[k].empty() || !std::isfinite(eRef)
                                    ? kNaN
                                    : sum / static_cast<double>(sortedPhases[k].size());
      for (const std::string& q : schema::speedAccuracyQuantities()) {
        if (q == "pfn_ks" || q == "restitution") continue;
        const auto v = r.values.find(q), w = ref->values.find(q);
        const bool have = v != r.values.end() && w != ref->values.end();
        r.errors[q] = have && r.state == "succeeded" && ref->state == "succeeded"
                          ? std::abs(v->second - w->second) / std::abs(w->second)
                          : kNaN;
      }
      r.errors["pfn_ks"] =
          r.state == "succeeded" && ref->state == "succeeded"
              ? ksDistance(numbersAt(sortedPfn[k], "pfn", "f"), numbersAt(sortedPfn[k], "pfn", "p"),
                           numbersAt(refPfn, "pfn", "f"), numbersAt(refPfn, "pfn", "p"))
              : kNaN;
    }
  }
  markParetoFront(sorted);
  return sorted;
}

json::value speedAccuracyJson(const std::vector<schema::SpeedAccuracyRun>& runs) {
  json::array quantities, out;
  for (const auto& q : schema::speedAccuracyQuantities()) quantities.emplace_back(q);
  std::string reference;
  json::object noiseFloor;
  for (const auto& r : runs) {
    if (r.series == "reference") reference = r.job;
    if (r.series == "seed") {
      for (const auto& [q, v] : r.errors) noiseFloor[q] = number(v);
    }
    json::object values, errors, pareto;
    for (const auto& [q, v] : r.values) values[q] = number(v);
    for (const auto& [q, v] : r.errors) errors[q] = number(v);
    bool any = false;
    for (const auto& [q, v] : r.pareto) {
      pareto[q] = v;
      any = any || v;
    }
    json::object row{{"job", r.job},
                     {"series", r.series},
                     {"steps_per_collision", number(r.stepsPerCollision)},
                     {"kn_factor", number(r.knFactor)},
                     {"dt", number(r.dt)},
                     {"kn", number(r.kn)},
                     {"gamma_n", number(r.gammaN)},
                     {"state", r.state},
                     {"wall_s", number(r.wallSeconds)},
                     {"particle_steps_per_s", number(r.particleStepsPerSecond)},
                     {"values", values},
                     {"errors", errors},
                     {"pareto", pareto},
                     {"on_pareto_front", any}};
    if (!r.diagnostic.empty()) row["diagnostic"] = r.diagnostic;
    out.push_back(std::move(row));
  }
  return json::object{
      {"quantities", quantities},
      {"reference", reference.empty() ? json::value(nullptr) : json::value(reference)},
      {"restitution_probe_speed", kRestitutionProbeSpeed},
      {"noise_floor", noiseFloor},
      {"runs", out}};
}

std::optional<std::string> probeJobOf(schema::Store& store, const std::string& studyId) {
  for (const auto& member : store.studyMembers(studyId)) {
    if (seriesOf(member) == kProbeSeries) return member.jobId;
  }
  return std::nullopt;
}

std::optional<schema::StabilityMap> storedStabilityMap(schema::Store& store,
                                                       const std::string& studyId) {
  const std::optional<std::string> probe = probeJobOf(store, studyId);
  if (!probe) return std::nullopt;
  const json::value map = storedStatistic(store, *probe, "stability_map");
  if (map.is_null()) return std::nullopt;
  return schema::stabilityMapFromJson(map);
}

}  // namespace granular::server
