#include "SpeedAccuracy.hpp"

#include <algorithm>
#include <boost/json.hpp>
#include <cmath>
#include <map>
#include <mutex>

#include "granular/engine/Probe.hpp"
#include "granular/engine/SceneSpec.hpp"
#include "granular/schema/JobSpecJson.hpp"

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
      if (e == r.errors.end() || !std::isfinite(e->second) || !std::isfinite(r.wallSeconds)) continue;
      bool dominated = false;
      for (const auto& s : runs) {
        if (&s == &r || s.series == "reference" || s.series == "seed") continue;
        const auto f = s.errors.find(q);
        if (f == s.errors.end() || !std::isfinite(f->second) || !std::isfinite(s.wallSeconds)) continue;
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
  for (const auto& member : store.studyMembers(studyId)) {
    const auto job = store.job(member.jobId);
    if (!job) continue;
    const json::value sweep = parse(member.sweep);
    schema::SpeedAccuracyRun r;
    r.job = job->id;
    r.state = schema::jobStateName(job->state);
    if (sweep.is_object()) {
      const auto& o = sweep.get_object();
      if (const auto* s = o.if_contains("series"); s && s->is_string()) r.series = std::string(s->get_string());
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
    // the restitution of a binary collision at this setting, by the engine (NaN if refused)
    std::vector<double> phase;
    try {
      const engine::SceneSpec scene = engine::sceneSpecFromJob(schema::jobSpecFromJsonText(job->params));
      const engine::RestitutionProbe p = engine::restitution(scene, kRestitutionProbeSpeed);
      r.values["restitution"] = p.restitution;
      if (std::isfinite(p.restitution)) phase = p.values;
    } catch (const std::exception&) {
      r.values["restitution"] = kNaN;
    }
    phases.push_back(std::move(phase));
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
    if (seriesOrder(x.series) != seriesOrder(y.series)) return seriesOrder(x.series) < seriesOrder(y.series);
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
      r.errors["pfn_ks"] = r.state == "succeeded" && ref->state == "succeeded"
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
  return json::object{{"quantities", quantities},
                      {"reference", reference.empty() ? json::value(nullptr) : json::value(reference)},
                      {"restitution_probe_speed", kRestitutionProbeSpeed},
                      {"noise_floor", noiseFloor},
                      {"runs", out}};
}

const schema::StabilityMap& stabilityMapFor(double kn) {
  static std::mutex mutex;
  static std::map<double, schema::StabilityMap> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(kn);
  if (it == cache.end()) {
    engine::StabilityMapOptions options;
    options.kn = kn;
    it = cache.emplace(kn, engine::stabilityMap(options)).first;
  }
  return it->second;
}

json::value stabilityMapJson(const schema::StabilityMap& map) {
  json::array laws;
  for (const auto& law : map.laws) {
    json::array points, boundaries;
    for (const auto& p : law.points) {
      json::object o{{"dt_fraction", p.dtFraction},
                     {"gamma_dt", p.gammaDt},
                     {"refused", p.refused},
                     {"restitution", number(p.restitution)},
                     {"restitution_reference", number(p.restitutionReference)},
                     {"restitution_error", number(p.restitutionError)},
                     {"energy_growth", std::isinf(p.energyGrowth) ? json::value("inf") : number(p.energyGrowth)},
                     {"stopped", p.stopped},
                     {"collision_stopped", p.collisionStopped}};
      if (p.stopped || p.collisionStopped || p.refused) o["diagnostic"] = p.diagnostic;
      points.push_back(std::move(o));
    }
    for (const auto& b : law.boundaries) {
      boundaries.push_back(json::object{{"gamma_dt", b.gammaDt},
                                        {"restitution_error_1pct", number(b.restitution1)},
                                        {"restitution_error_10pct", number(b.restitution10)},
                                        {"energy_grows", number(b.energyGrows)},
                                        {"blow_up", number(b.blowUp)},
                                        {"refused", number(b.refused)},
                                        {"analytic", number(b.analytic)}});
    }
    laws.push_back(json::object{{"law", schema::contactLawName(law.law)},
                                {"kn", law.kn},
                                {"dt_unit", law.dtUnit},
                                {"reference_overlap", law.referenceOverlap},
                                {"impact_speed", law.impactSpeed},
                                {"boundaries", boundaries},
                                {"points", points}});
  }
  return json::object{{"dt_fraction_of", "2/omega of the undamped two-body mode"},
                      {"energy_threshold", map.energyThreshold},
                      {"periods", map.periods},
                      {"overlap_bound", map.overlapBound},
                      {"laws", laws}};
}

}  // namespace granular::server
