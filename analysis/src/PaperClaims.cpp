// The paper's numbers and claims, each beside the measure of ours that answers it, and the
// verdict rule. The table kClaims below is the one place where the paper's numbers are written.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/ForceLaw.hpp"
#include "granular/analysis/Reproduction.hpp"

namespace granular::analysis {

using schema::kNotANumber;
using schema::Statistics;

// both indexed by the enumerator's value, in declaration order
const char* claimKindName(ClaimKind kind) {
  static constexpr const char* kNames[] = {"value", "greater", "less", "range"};
  static_assert(std::size(kNames) == static_cast<std::size_t>(ClaimKind::Range) + 1);
  const auto k = static_cast<std::size_t>(kind);
  return k < std::size(kNames) ? kNames[k] : "value";
}

const char* verdictName(Verdict verdict) {
  static constexpr const char* kNames[] = {"agrees", "differs", "not_computed"};
  static_assert(std::size(kNames) == static_cast<std::size_t>(Verdict::NotComputed) + 1);
  const auto k = static_cast<std::size_t>(verdict);
  return k < std::size(kNames) ? kNames[k] : "not_computed";
}

Judgement judgeClaim(ClaimKind kind, double value, double upper, double tolerance,
                     const Measurement& ours) {
  Judgement j;
  if (!ours.computed() || !std::isfinite(ours.mean) || !std::isfinite(ours.standardError) ||
      ours.standardError < 0.0) {
    return j;
  }
  const double se = ours.standardError;
  const double margin = std::max(2.0 * se, std::isfinite(tolerance) ? tolerance : 0.0);
  j.margin = margin;
  // the signed distance from what the claim allows (0 inside it)
  double outside = 0.0;
  bool agrees = false;
  switch (kind) {
    case ClaimKind::Value:
      outside = ours.mean - value;
      agrees = std::abs(outside) <= margin;
      break;
    case ClaimKind::Greater:
      outside = std::min(0.0, ours.mean - value);
      agrees = ours.mean > value - margin;
      break;
    case ClaimKind::Less:
      outside = std::max(0.0, ours.mean - value);
      agrees = ours.mean < value + margin;
      break;
    case ClaimKind::Range:
      outside =
          ours.mean < value ? ours.mean - value : (ours.mean > upper ? ours.mean - upper : 0.0);
      agrees = ours.mean >= value - margin && ours.mean <= upper + margin;
      break;
  }
  j.verdict = agrees ? Verdict::Agrees : Verdict::Differs;
  j.deviationSe = se > 0.0 ? outside / se : (outside == 0.0 ? 0.0 : kNotANumber);
  return j;
}

namespace {

std::string number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", x);
  return buffer;
}

// ---- finding the points of a series

/// Why a series has no usable point.
std::string missingSeries(const char* series) {
  return std::string("the series has not run: the study has no series \"") + series + "\"";
}

const SeriesPoint* pointAt(const ReproductionData& d, const char* series, const char* key,
                           double value, std::string& why) {
  const auto it = d.series.find(series);
  if (it == d.series.end()) {
    why = missingSeries(series);
    return nullptr;
  }
  for (const SeriesPoint& p : it->second) {
    const auto v = p.values.find(key);
    if (v != p.values.end() && std::abs(v->second - value) <= 1e-9 * std::max(1.0, value))
      return &p;
  }
  why = std::string("the series has not run: series \"") + series + "\" has no point " + key +
        " = " + number(value);
  return nullptr;
}

/// The point of the largest (or smallest) value of key; a series that does not sweep key:
/// its first point.
const SeriesPoint* extremePoint(const ReproductionData& d, const char* series, const char* key,
                                bool largest, std::string& why) {
  const auto it = d.series.find(series);
  if (it == d.series.end() || it->second.empty()) {
    why = missingSeries(series);
    return nullptr;
  }
  const SeriesPoint* best = &it->second.front();
  for (const SeriesPoint& p : it->second) {
    const auto v = p.values.find(key);
    const auto b = best->values.find(key);
    if (v == p.values.end() || b == best->values.end()) continue;
    if (largest ? v->second > b->second : v->second < b->second) best = &p;
  }
  return best;
}

const SeriesPoint* firstPoint(const ReproductionData& d, const char* series, std::string& why) {
  return extremePoint(d, series, "n", true, why);
}

// ---- ours: a per-seed number, its mean and standard error

using Extract = double (*)(const Statistics&);

/// The mean over the point's seeds of f and its standard error, or why not.
Measurement seedMean(const SeriesPoint* p, const std::string& why, Extract f) {
  Measurement m;
  if (p == nullptr) {
    m.reason = why;
    return m;
  }
  const std::string where = p->label + ": ";
  if (p->samples.empty()) {
    if (p->failed > 0) {
      m.reason = where + "job failed (" + std::to_string(p->failed) + " of " +
                 std::to_string(p->jobs) + " jobs failed or were cancelled)";
    } else if (p->pending > 0) {
      m.reason = where + "the series has not run yet (" + std::to_string(p->pending) + " of " +
                 std::to_string(p->jobs) + " jobs queued or running)";
    } else {
      m.reason = where + "no succeeded job";
    }
    return m;
  }
  std::vector<double> x;
  for (const Statistics& s : p->samples) {
    const double v = f(s);
    if (std::isfinite(v)) x.push_back(v);
  }
  if (x.empty()) {
    m.reason = where + "statistic null (not computed, or too few contacts, in every seed)";
    return m;
  }
  m.seeds = x.size();
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
  if (x.size() < 2) {
    m.reason = where + "too few seeds (" + std::to_string(x.size()) +
               " with a value; a standard error needs 2)";
    return m;
  }
  m.standardError = standardErrorOf(x, m.mean);
  return m;
}

/// a - b, standard errors added in quadrature.
Measurement difference(const Measurement& a, const Measurement& b) {
  Measurement m;
  if (!a.computed() || !b.computed()) {
    m.reason = !a.computed() ? a.reason : b.reason;
    return m;
  }
  m.mean = a.mean - b.mean;
  m.standardError = std::hypot(a.standardError, b.standardError);
  m.seeds = std::min(a.seeds, b.seeds);
  return m;
}

Measurement atPoint(const ReproductionData& d, const char* series, const char* key, double value,
                    Extract f) {
  std::string why;
  const SeriesPoint* p = pointAt(d, series, key, value, why);
  return seedMean(p, why, f);
}

Measurement atExtreme(const ReproductionData& d, const char* series, const char* key, bool largest,
                      Extract f) {
  std::string why;
  const SeriesPoint* p = extremePoint(d, series, key, largest, why);
  return seedMean(p, why, f);
}

Measurement atFirst(const ReproductionData& d, const char* series, Extract f) {
  std::string why;
  const SeriesPoint* p = firstPoint(d, series, why);
  return seedMean(p, why, f);
}

Measurement friction(const ReproductionData& d, double mu, Extract f) {
  return atPoint(d, kSeriesFriction, "mu", mu, f);
}

// ---- per-seed numbers of the statistics

using Distribution = std::optional<schema::ForceDistribution> Statistics::*;

template <Distribution D>
double fitA(const Statistics& s) {
  const auto& d = s.*D;
  return d && d->fit ? d->fit->a : kNotANumber;
}
template <Distribution D>
double fitB(const Statistics& s) {
  const auto& d = s.*D;
  return d && d->fit ? d->fit->b : kNotANumber;
}
template <Distribution D>
double fitBeta(const Statistics& s) {
  const auto& d = s.*D;
  return d && d->fit ? d->fit->beta : kNotANumber;
}
/// The goodness of a fit per degree of freedom: the deviance of a Poisson fit, the chi-square
/// of a chi2 fit (each near 1 for a model that describes the data).
template <Distribution D>
double fitMisfit(const Statistics& s) {
  const auto& d = s.*D;
  if (!d || !d->fit) return kNotANumber;
  return d->fit->method == "chi2" ? d->fit->reducedChiSquare : d->fit->deviancePerDof;
}
template <Distribution D, Distribution E>
double betaDifference(const Statistics& s) {
  return fitBeta<D>(s) - fitBeta<E>(s);
}

/// The f of the largest P(f) at 0.3 <= f <= 3 (above the small-force upturn).
template <Distribution D>
double peakPosition(const Statistics& s) {
  const auto& d = s.*D;
  if (!d) return kNotANumber;
  double best = -1.0, at = kNotANumber;
  for (std::size_t k = 0; k < d->f.size(); ++k) {
    if (d->f[k] < 0.3 || d->f[k] > 3.0 || !(d->p[k] > best)) continue;
    best = d->p[k];
    at = d->f[k];
  }
  return at;
}

/// The upturn at small forces: P of the first bin minus the least P of the bins up to f = 1
/// after it (> 0: P rises again towards f = 0).
template <Distribution D>
double upturn(const Statistics& s) {
  const auto& d = s.*D;
  if (!d || d->f.size() < 3) return kNotANumber;
  double least = INFINITY;
  for (std::size_t k = 1; k < d->f.size() && d->f[k] <= 1.0; ++k) least = std::min(least, d->p[k]);
  return std::isfinite(least) ? d->p.front() - least : kNotANumber;
}

/// The fraction of the set's contacts with f_n < 0.2 (the bins below 0.2).
double smallForceFraction(const Statistics& s) {
  if (!s.pfn || s.pfn->samples == 0) return kNotANumber;
  std::size_t below = 0;
  for (std::size_t k = 0; k < s.pfn->f.size(); ++k)
    if (s.pfn->f[k] + 0.5 * s.pfn->binWidth <= 0.2 + 1e-9) below += s.pfn->counts[k];
  return static_cast<double>(below) / static_cast<double>(s.pfn->samples);
}

/// The mean of ln(P / Eq. 1 fit) over the bins 2.5 <= f <= 5 with data (< 0: the data fall
/// off faster than the fit).
double tailAgainstFit(const Statistics& s) {
  if (!s.pfn || !s.pfn->fit || !std::isfinite(s.pfn->fit->beta)) return kNotANumber;
  const schema::ForceLawFit& fit = *s.pfn->fit;
  double sum = 0.0;
  int bins = 0;
  for (std::size_t k = 0; k < s.pfn->f.size(); ++k) {
    const double f = s.pfn->f[k];
    const double model = forceLawDensity(f, fit.a, fit.b, fit.beta);
    if (f < 2.5 || f > 5.0 || !(s.pfn->p[k] > 0.0) || !(model > 0.0)) continue;
    sum += std::log(s.pfn->p[k] / model);
    ++bins;
  }
  return bins > 0 ? sum / bins : kNotANumber;
}

/// Range of the normal force correlation: the largest r at which F(r) differs from its tail
/// (the mean over the last 1 d) by more than 5 % of the tail.
double correlationRange(const Statistics& s) {
  if (!s.forceCorrelation || s.forceCorrelation->r.empty()) return kNotANumber;
  const schema::ForceCorrelation& c = *s.forceCorrelation;
  const double rEnd = c.r.back();
  double tail = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < c.r.size(); ++k) {
    if (c.r[k] >= rEnd - 1.0 && c.pairs[k] > 0 && std::isfinite(c.normal[k])) {
      tail += c.normal[k];
      ++n;
    }
  }
  if (n == 0 || !(tail > 0.0)) return kNotANumber;
  tail /= n;
  double range = kNotANumber;
  for (std::size_t k = 0; k < c.r.size(); ++k) {
    if (c.pairs[k] == 0 || !std::isfinite(c.normal[k])) continue;
    if (std::isnan(range)) range = c.r[k];
    if (std::abs(c.normal[k] - tail) > 0.05 * tail) range = c.r[k];
  }
  return range;
}

/// The largest F(r) of the normal forces at r <= 1.5 d.
double correlationPeak(const Statistics& s) {
  if (!s.forceCorrelation) return kNotANumber;
  double best = kNotANumber;
  const schema::ForceCorrelation& c = *s.forceCorrelation;
  for (std::size_t k = 0; k < c.r.size(); ++k)
    if (c.r[k] <= 1.5 && c.pairs[k] > 0 && (std::isnan(best) || c.normal[k] > best))
      best = c.normal[k];
  return best;
}

/// The centre of the first F(r) bin holding a pair of contact points [d].
double closestContactPoints(const Statistics& s) {
  if (!s.forceCorrelation) return kNotANumber;
  const schema::ForceCorrelation& c = *s.forceCorrelation;
  for (std::size_t k = 0; k < c.r.size(); ++k)
    if (c.pairs[k] > 0) return c.r[k];
  return kNotANumber;
}

/// The first peak (largest value) of the contact points' g(r).
double rdfPeak(const Statistics& s) {
  if (!s.contactRdf || s.contactRdf->g.empty()) return kNotANumber;
  return *std::max_element(s.contactRdf->g.begin(), s.contactRdf->g.end());
}

/// The share of P(theta) (all contacts) with lo < theta < hi [deg].
double angleShare(const Statistics& s, double lo, double hi) {
  if (!s.contactAngles || s.contactAngles->allCount == 0) return kNotANumber;
  const schema::ContactAngles& a = *s.contactAngles;
  double share = 0.0;
  for (std::size_t k = 0; k < a.thetaDeg.size(); ++k)
    if (a.thetaDeg[k] > lo && a.thetaDeg[k] < hi) share += a.all[k] * a.binWidthDeg;
  return share;
}
double angleShare45To90(const Statistics& s) { return angleShare(s, 45.0, 90.0); }
double angleShare60To90(const Statistics& s) { return angleShare(s, 60.0, 90.0); }

/// The mean contact angle of P(theta) (all contacts) [deg].
double meanAngle(const Statistics& s) {
  if (!s.contactAngles || s.contactAngles->allCount == 0) return kNotANumber;
  const schema::ContactAngles& a = *s.contactAngles;
  double mass = 0.0, first = 0.0;
  for (std::size_t k = 0; k < a.thetaDeg.size(); ++k) {
    mass += a.all[k];
    first += a.all[k] * a.thetaDeg[k];
  }
  return mass > 0.0 ? first / mass : kNotANumber;
}

/// |<cos^2 theta> - 1/3| of a P(theta): 0 for isotropic contacts.
double anisotropy(const std::vector<double>& theta, const std::vector<double>& p) {
  double mass = 0.0, second = 0.0;
  for (std::size_t k = 0; k < theta.size(); ++k) {
    const double c = std::cos(theta[k] * M_PI / 180.0);
    mass += p[k];
    second += p[k] * c * c;
  }
  return mass > 0.0 ? std::abs(second / mass - 1.0 / 3.0) : kNotANumber;
}

/// How much more anisotropic the strong contacts (f_n > fcut) are than all contacts.
double strongAnisotropyExcess(const Statistics& s) {
  if (!s.contactAngles || s.contactAngles->strongCount == 0) return kNotANumber;
  const schema::ContactAngles& a = *s.contactAngles;
  return anisotropy(a.thetaDeg, a.strong) - anisotropy(a.thetaDeg, a.all);
}

/// The networks' arrays sorted by f_cut: (f_cut, value) pairs of the member.
std::vector<std::pair<double, double>> byFcut(const schema::ForceNetworks& n,
                                              const std::vector<double>& values) {
  std::vector<std::pair<double, double>> out;
  for (std::size_t k = 0; k < n.fcut.size() && k < values.size(); ++k)
    out.emplace_back(n.fcut[k], values[k]);
  std::sort(out.begin(), out.end());
  return out;
}

/// The share of the total normal force carried by the contacts above the f_cut at which half
/// the contacts lie above it (linear interpolation in f_cut).
double forceShareOfHalfTheContacts(const Statistics& s) {
  if (!s.networks) return kNotANumber;
  const auto contacts = byFcut(*s.networks, s.networks->contactsAbove);
  const auto force = byFcut(*s.networks, s.networks->forceAbove);
  for (std::size_t k = 1; k < contacts.size(); ++k) {
    const double c0 = contacts[k - 1].second, c1 = contacts[k].second;
    if (c0 >= 0.5 && c1 <= 0.5 && c0 > c1) {
      const double t = (c0 - 0.5) / (c0 - c1);
      return force[k - 1].second + t * (force[k].second - force[k - 1].second);
    }
  }
  return kNotANumber;
}

/// z of the sub-network at the largest f_cut of the grid that still has one.
double coordinationAtLargestFcut(const Statistics& s) {
  if (!s.networks) return kNotANumber;
  const auto z = byFcut(*s.networks, s.networks->coordination);
  const auto particles = byFcut(
      *s.networks, std::vector<double>(s.networks->particles.begin(), s.networks->particles.end()));
  for (std::size_t k = z.size(); k-- > 0;)
    if (particles[k].second > 0 && std::isfinite(z[k].second)) return z[k].second;
  return kNotANumber;
}

/// The largest rise of z(f_cut) from one grid point to the next (<= 0: z never rises).
double largestCoordinationRise(const Statistics& s) {
  if (!s.networks) return kNotANumber;
  const auto z = byFcut(*s.networks, s.networks->coordination);
  double rise = kNotANumber;
  for (std::size_t k = 1; k < z.size(); ++k) {
    if (!std::isfinite(z[k].second) || !std::isfinite(z[k - 1].second) || z[k].second <= 0.0)
      continue;
    const double r = z[k].second - z[k - 1].second;
    rise = std::isnan(rise) ? r : std::max(rise, r);
  }
  return rise;
}

/// The mean cluster size of the sub-network at the first f_cut above 2.
double clusterSizeAbove2(const Statistics& s) {
  if (!s.networks) return kNotANumber;
  const auto size = byFcut(*s.networks, s.networks->meanClusterSize);
  for (const auto& [fcut, v] : size)
    if (fcut > 2.0 + 1e-9) return v;
  return kNotANumber;
}

double phiBulk(const Statistics& s) { return s.packing.phiBulk; }
double zMean(const Statistics& s) { return s.packing.zMean; }
double coulombFraction(const Statistics& s) { return s.packing.coulombFraction; }
double baseContacts(const Statistics& s) {
  return s.pfnBase ? static_cast<double>(s.pfnBase->samples) : kNotANumber;
}
double bulkContacts(const Statistics& s) {
  return s.pfn ? static_cast<double>(s.pfn->samples) : kNotANumber;
}

constexpr Distribution kPfn = &Statistics::pfn;
constexpr Distribution kPartial = &Statistics::pfnPartial;
constexpr Distribution kPft = &Statistics::pft;
constexpr Distribution kBase = &Statistics::pfnBase;
constexpr Distribution kWall = &Statistics::pfnWall;

/// Fig. 13: the share of the large absolute forces (F_n > 2 F̄) in the lower half of the
/// packing minus that in the upper half, per flat-base seed.
Measurement largeForcesWithDepth(const ReproductionData& d) {
  Measurement m;
  std::string why;
  const SeriesPoint* p = extremePoint(d, kSeriesFlat, "n", true, why);
  if (p == nullptr || d.flatForces.empty()) {
    m = seedMean(p, why, [](const Statistics&) { return kNotANumber; });
    if (m.reason.empty()) m.reason = "statistic null (no contacts)";
    return m;
  }
  std::vector<double> x;
  for (const ForceDepthSample& s : d.flatForces) {
    if (s.fn.empty()) continue;
    const double mean = std::accumulate(s.fn.begin(), s.fn.end(), 0.0) / s.fn.size();
    const double middle = 0.5 * (s.zBase + s.zTop);
    double lower = 0.0, upper = 0.0;
    for (std::size_t k = 0; k < s.fn.size(); ++k) {
      if (!(s.fn[k] > 2.0 * mean)) continue;
      (s.z[k] < middle ? lower : upper) += 1.0;
    }
    if (lower + upper > 0.0) x.push_back((lower - upper) / (lower + upper));
  }
  if (x.empty()) {
    m.reason = p->label + ": statistic null (no force above 2 F̄)";
    return m;
  }
  m.seeds = x.size();
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / x.size();
  if (x.size() < 2) {
    m.reason = p->label + ": too few seeds (1 with a value; a standard error needs 2)";
    return m;
  }
  m.standardError = standardErrorOf(x, m.mean);
  return m;
}

Measurement notMeasured(const ReproductionData&) {
  Measurement m;
  m.reason =
      "statistic null: granular computes P(theta) of the strong contacts at one f_cut per job "
      "(the analysis fcut); a study sweeping analysis fcut is needed";
  return m;
}

constexpr double kNone = kNotANumber;

// The paper's numbers and claims. Tolerances: where the paper gives one (Mueth et al.'s
// beta = 1.5 +- 0.1), that; for a number given to some digits, half a unit of its last digit;
// for words ("near", "weak", "approximately") our reading, said so in the note; bounds (a trend,
// "less than") take none: the 2 standard errors of ours decide.
const PaperClaim kClaims[] = {
    // Sec. II: the packings
    {"sec2.phi.mu0", 0, "Sec. II, Model and Method, para. 2",
     "Amorphous packings (with packing fraction phi ~ 0.60) were generated by allowing an "
     "initially dilute system to settle under gravity",
     ClaimKind::Value, 0.60, kNone, 0.005, "half a unit of the last digit",
     "phi_bulk of the friction series at mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, phiBulk); }},
    {"sec2.phi.mu0.1", 0, "Sec. II, Model and Method, para. 2",
     "Amorphous packings (with packing fraction phi ~ 0.60)", ClaimKind::Value, 0.60, kNone, 0.005,
     "half a unit of the last digit", "phi_bulk of the friction series at mu = 0.1",
     [](const ReproductionData& d) { return friction(d, 0.1, phiBulk); }},
    {"sec2.phi.mu0.5", 0, "Sec. II, Model and Method, para. 2",
     "Amorphous packings (with packing fraction phi ~ 0.60)", ClaimKind::Value, 0.60, kNone, 0.005,
     "half a unit of the last digit", "phi_bulk of the friction series at mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, phiBulk); }},

    // Fig. 1
    {"fig1.law", 1, "Sec. III.A, para. 2; Fig. 1(a) caption",
     "In Fig. 1(a) we see that the form of P(f_n) is the same for both Hookean or Hertzian "
     "contact force laws.",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta of the Eq. (1) fit of bulk P(f_n): Hertz 20x20 minus Hooke 40x40 (flat)",
     [](const ReproductionData& d) {
       return difference(atFirst(d, kSeriesHertz, fitBeta<kPfn>),
                         atExtreme(d, kSeriesFlat, "n", true, fitBeta<kPfn>));
     }},
    {"fig1.size", 1, "Sec. III.A, para. 2",
     "Varying the system size has no effect (other than improving the statistics of the data).",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta of bulk P(f_n): the largest minus the smallest N of the size series",
     [](const ReproductionData& d) {
       return difference(atExtreme(d, kSeriesSize, "n", true, fitBeta<kPfn>),
                         atExtreme(d, kSeriesSize, "n", false, fitBeta<kPfn>));
     }},
    {"fig1.cylinder", 1, "Sec. III.A, para. 2; Fig. 1(b) caption",
     "computations of P(f_n) in the bulk of a periodic or confined system ... are "
     "indistinguishable",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta of bulk P(f_n): cylinder D = 20 d minus the largest periodic N of the size series",
     [](const ReproductionData& d) {
       return difference(atFirst(d, kSeriesCylinder, fitBeta<kPfn>),
                         atExtreme(d, kSeriesSize, "n", true, fitBeta<kPfn>));
     }},
    {"fig1.base", 1, "Sec. III.A, para. 2",
     "computations of P(f_n) ... at the base of the periodic system ... are indistinguishable",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta: P(f_n) on the flat base minus bulk P(f_n), flat series",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, betaDifference<kBase, kPfn>);
     }},
    {"fig1.wall", 1, "Sec. III.A, para. 2",
     "computations of P(f_n) ... at the sidewalls of the cylinder are indistinguishable",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta: P(f_n) on the cylinder wall minus bulk P(f_n), cylinder series",
     [](const ReproductionData& d) {
       return atFirst(d, kSeriesCylinder, betaDifference<kWall, kPfn>);
     }},
    {"fig1.base_contacts", 1, "Sec. III.A, para. 2", "the number of contacts in the plane (~ 10^4)",
     ClaimKind::Range, 3162.0, 31623.0, 0.0, "~ 10^4: within a factor sqrt(10)",
     "contacts on the flat base, flat series",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, baseContacts); }},
    {"fig1.bulk_contacts", 1, "Sec. III.A, para. 2",
     "the number of particle-particle contacts in the bulk (~ 10^5 - 10^6)", ClaimKind::Range, 1e5,
     1e6, 0.0, "the range the paper gives", "bulk contacts of P(f_n), flat series",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, bulkContacts); }},

    // Fig. 2
    {"fig2.full.a", 2, "Sec. III.A, para. 3; Fig. 2 caption",
     "The P(f_n) computed over all contact forces ... with best fit parameters a = 2.55",
     ClaimKind::Value, 2.55, kNone, 0.005, "half a unit of the last digit",
     "a of the Eq. (1) fit of bulk P(f_n), flat series (N = 128000 in the paper)",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, fitA<kPfn>); }},
    {"fig2.full.b", 2, "Sec. III.A, para. 3; Fig. 2 caption", "... b = 0.65", ClaimKind::Value,
     0.65, kNone, 0.005, "half a unit of the last digit", "b of the fit of bulk P(f_n), flat",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, fitB<kPfn>); }},
    {"fig2.full.beta", 2, "Sec. III.A, para. 3", "... and beta = 1.35", ClaimKind::Value, 1.35,
     kNone, 0.005, "half a unit of the last digit", "beta of the fit of bulk P(f_n), flat",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, fitBeta<kPfn>); }},
    {"fig2.full.beta_caption", 2, "Fig. 2 caption",
     "we fit to Eq. (1) (solid line) using a = 2.55, b = 0.65, and beta = 1.32", ClaimKind::Value,
     1.32, kNone, 0.005, "half a unit of the last digit (the caption's beta; the text says 1.35)",
     "beta of the fit of bulk P(f_n), flat",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesFlat, "n", true, fitBeta<kPfn>); }},
    {"fig2.full.tail", 2, "Sec. III.A, para. 3",
     "agreeing well with Eq. (1) up to f ~ 2, but falling off more quickly than Eq. (1) for "
     "large f",
     ClaimKind::Less, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "mean ln(P / fit) of bulk P(f_n) over 2.5 <= f <= 5, flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, tailAgainstFit);
     }},
    {"fig2.partial.a", 2, "Sec. III.A, para. 3; Fig. 2 caption",
     "The fit to Eq. (1) with a = 3.1 [partial set: F_n < mg excluded]", ClaimKind::Value, 3.1,
     kNone, 0.05, "half a unit of the last digit", "a of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitA<kPartial>);
     }},
    {"fig2.partial.b", 2, "Sec. III.A, para. 3; Fig. 2 caption", "... b = 0.78", ClaimKind::Value,
     0.78, kNone, 0.005, "half a unit of the last digit",
     "b of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitB<kPartial>);
     }},
    {"fig2.partial.beta", 2, "Sec. III.A, para. 3; Fig. 2 caption", "... and beta = 1.55",
     ClaimKind::Value, 1.55, kNone, 0.005, "half a unit of the last digit",
     "beta of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitBeta<kPartial>);
     }},
    {"fig2.partial.better", 2, "Sec. III.A, para. 3",
     "[the partial fit] is much better than when data for small forces is included",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "misfit per degree of freedom (deviance, or chi-square for chi2 fits) of the full fit minus "
     "that of the partial fit, flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, [](const Statistics& s) {
         return fitMisfit<kPfn>(s) - fitMisfit<kPartial>(s);
       });
     }},
    {"fig2.mueth.a", 2, "Sec. III.A, para. 1 and 3",
     "Mueth et al. ... found a = 3.0 ... Our simulation data is in good qualitative and "
     "quantitative agreement with previous experimental results",
     ClaimKind::Value, 3.0, kNone, 0.05, "half a unit of the last digit",
     "a of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitA<kPartial>);
     }},
    {"fig2.mueth.b", 2, "Sec. III.A, para. 1 and 3", "Mueth et al. ... found ... b = 0.75",
     ClaimKind::Value, 0.75, kNone, 0.005, "half a unit of the last digit",
     "b of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitB<kPartial>);
     }},
    {"fig2.mueth.beta", 2, "Sec. III.A, para. 1 and 3",
     "Mueth et al. ... found ... beta = 1.5 +- 0.1 for loaded glass spheres", ClaimKind::Value, 1.5,
     kNone, 0.1, "the experiment's stated error", "beta of the fit of the partial P(f_n), flat",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesFlat, "n", true, fitBeta<kPartial>);
     }},

    // Fig. 3
    {"fig3.slower", 3, "Sec. III.A, para. 5",
     "In comparison with the normal forces, P(f_t) decays more slowly than P(f_n).",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "beta of P(f_n) minus beta of P(f_t), largest N of the size series",
     [](const ReproductionData& d) {
       return atExtreme(d, kSeriesSize, "n", true, betaDifference<kPfn, kPft>);
     }},
    {"fig3.a", 3, "Sec. III.A, para. 5; Fig. 3 caption",
     "Fitting Eq. (1) to the bulk data for the largest system (N = 128000), we find good "
     "agreement with a = 2.5",
     ClaimKind::Value, 2.5, kNone, 0.05, "half a unit of the last digit",
     "a of the fit of bulk P(f_t), largest N of the size series",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesSize, "n", true, fitA<kPft>); }},
    {"fig3.b", 3, "Sec. III.A, para. 5", "... b = 0.7", ClaimKind::Value, 0.7, kNone, 0.05,
     "half a unit of the last digit", "b of the fit of bulk P(f_t), largest N",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesSize, "n", true, fitB<kPft>); }},
    {"fig3.beta", 3, "Sec. III.A, para. 5", "... and beta = 1.4", ClaimKind::Value, 1.4, kNone,
     0.05, "half a unit of the last digit", "beta of the fit of bulk P(f_t), largest N",
     [](const ReproductionData& d) { return atExtreme(d, kSeriesSize, "n", true, fitBeta<kPft>); }},

    // Fig. 4
    {"fig4.peak.mu0", 4, "Fig. 4 caption",
     "Frictionless packings (mu = 0) exhibit a well-defined peak in P(f_n) near f_n = 1",
     ClaimKind::Value, 1.0, kNone, 0.25, "our reading of 'near': 0.25",
     "f_n of the largest P(f_n) at 0.3 <= f_n <= 3, mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, peakPosition<kPfn>); }},
    {"fig4.no_upturn.mu0", 4, "Sec. III.A, para. 8",
     "In frictionless packings, P(f_n) does not show an upturn at small f_n", ClaimKind::Less, 0.0,
     kNone, 0.0, "bound: 2 standard errors",
     "upturn: P(f_n) of the first bin minus the least P(f_n) of the later bins up to f_n = 1, "
     "mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, upturn<kPfn>); }},
    {"fig4.upturn.mu0.1", 4, "Sec. III.A, para. 6; Fig. 4 caption",
     "for mu > 0, P(f_n) has an upturn at very small forces ... even for low frictional "
     "packings",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors", "upturn of P(f_n), mu = 0.1",
     [](const ReproductionData& d) { return friction(d, 0.1, upturn<kPfn>); }},
    {"fig4.upturn.mu0.5", 4, "Sec. III.A, para. 6",
     "for mu > 0, P(f_n) has an upturn at very small forces", ClaimKind::Greater, 0.0, kNone, 0.0,
     "bound: 2 standard errors", "upturn of P(f_n), mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, upturn<kPfn>); }},
    {"fig4.upturn_grows", 4, "Sec. III.A, para. 6; Fig. 4 caption",
     "The amplitude of this upturn increases with increasing friction coefficient.",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "upturn of P(f_n) at mu = 0.5 minus that at mu = 0.1",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.5, upturn<kPfn>), friction(d, 0.1, upturn<kPfn>));
     }},
    {"fig4.peak_shifts", 4, "Fig. 4 caption",
     "and the position of the peak also shifts to larger f_n", ClaimKind::Greater, 0.0, kNone, 0.0,
     "bound: 2 standard errors", "peak position of P(f_n) at mu = 0.5 minus that at mu = 0",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.5, peakPosition<kPfn>),
                         friction(d, 0.0, peakPosition<kPfn>));
     }},
    {"fig4.beta_trend", 4, "Sec. III.A, para. 6; Sec. IV, para. 2",
     "the exponential tail becomes slightly steeper with decreasing friction, i.e. beta "
     "increases as mu decreases",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "beta of bulk P(f_n) at mu = 0 minus that at mu = 0.5",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.0, fitBeta<kPfn>), friction(d, 0.5, fitBeta<kPfn>));
     }},
    {"fig4.small_forces", 4, "Sec. III.A, para. 7; Sec. IV, para. 2",
     "the fraction of particle-particle contacts, or bonds, experiencing small forces increases "
     "with increasing mu",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "fraction of bulk contacts with f_n < 0.2 at mu = 0.5 minus that at mu = 0",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.5, smallForceFraction),
                         friction(d, 0.0, smallForceFraction));
     }},
    {"fig4.contacts", 4, "Sec. III.A, para. 7",
     "even though the total number of contacts decreases with increasing mu", ClaimKind::Greater,
     0.0, kNone, 0.0, "bound: 2 standard errors", "z_mean at mu = 0 minus z_mean at mu = 0.5",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.0, zMean), friction(d, 0.5, zMean));
     }},
    {"fig4.coulomb", 4, "Sec. III.A, para. 7",
     "the fraction of particles that are close to the Coulomb yield criterion F_t ~ mu F_n ... "
     "increase as mu -> 0",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "coulomb_fraction at mu = 0.1 minus that at mu = 0.5",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.1, coulombFraction), friction(d, 0.5, coulombFraction));
     }},

    // Fig. 5
    {"fig5.no_trend", 5, "Sec. III.A, para. 8",
     "For completeness we show the corresponding distributions P(f_t) ... we do not find any "
     "significant systematic trend with mu.",
     ClaimKind::Value, 0.0, kNone, 0.0, "equality: 2 standard errors",
     "beta of bulk P(f_t) at mu = 0.5 minus that at mu = 0.1",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.5, fitBeta<kPft>), friction(d, 0.1, fitBeta<kPft>));
     }},

    // Fig. 6
    {"fig6.range.mu0", 6, "Sec. III.B, para. 2; abstract",
     "forces are correlated, but only over short distances, extending to less than three "
     "particle diameters in the bulk",
     ClaimKind::Less, 3.0, kNone, 0.0, "bound: 2 standard errors",
     "largest r where F(r) of f_n departs from its tail by more than 5 %, mu = 0 [d]",
     [](const ReproductionData& d) { return friction(d, 0.0, correlationRange); }},
    {"fig6.range.mu0.5", 6, "Sec. III.B, para. 2",
     "extending to less than three particle diameters in the bulk", ClaimKind::Less, 3.0, kNone,
     0.0, "bound: 2 standard errors", "the same at mu = 0.5 [d]",
     [](const ReproductionData& d) { return friction(d, 0.5, correlationRange); }},
    {"fig6.friction", 6, "Sec. III.B, para. 2",
     "the effect of friction on these correlations is very weak, with the frictional packing "
     "exhibiting only a very slight increase in local correlation",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "largest F(r) of f_n at r <= 1.5 d: mu = 0.5 minus mu = 0",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.5, correlationPeak), friction(d, 0.0, correlationPeak));
     }},
    {"fig6.rmin", 6, "Sec. III.B, para. 1",
     "For monodisperse spheres in 3D the minimum separation, r_min ~ d/2", ClaimKind::Value, 0.5,
     kNone, 0.05, "one bin of F(r) at the default r_bin_width (0.05 d)",
     "centre of the first F(r) bin holding a pair of contact points, mu = 0.5 [d]",
     [](const ReproductionData& d) { return friction(d, 0.5, closestContactPoints); }},

    // Fig. 7
    {"fig7.majority.mu0", 7, "Sec. III.C, para. 1",
     "In all cases, the majority of contact angles lie in the range 45 < theta < 90 degrees.",
     ClaimKind::Greater, 0.5, kNone, 0.0, "bound: 2 standard errors",
     "share of P(theta) at 45 < theta < 90, mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, angleShare45To90); }},
    {"fig7.majority.mu0.1", 7, "Sec. III.C, para. 1",
     "the majority of contact angles lie in the range 45 < theta < 90 degrees", ClaimKind::Greater,
     0.5, kNone, 0.0, "bound: 2 standard errors", "the same at mu = 0.1",
     [](const ReproductionData& d) { return friction(d, 0.1, angleShare45To90); }},
    {"fig7.majority.mu0.5", 7, "Sec. III.C, para. 1",
     "the majority of contact angles lie in the range 45 < theta < 90 degrees", ClaimKind::Greater,
     0.5, kNone, 0.0, "bound: 2 standard errors", "the same at mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, angleShare45To90); }},
    {"fig7.weak", 7, "Sec. III.C, para. 1",
     "the distribution of contact angles has only a weak dependence on friction", ClaimKind::Value,
     0.0, kNone, 3.0, "our reading of 'weak': 3 degrees",
     "mean contact angle at mu = 0 minus that at mu = 0.5 [deg]",
     [](const ReproductionData& d) {
       return difference(friction(d, 0.0, meanAngle), friction(d, 0.5, meanAngle));
     }},
    {"fig7.splitting", 7, "Sec. IV, para. 4",
     "the 'splitting angle' theta_s = 90 - theta ... does seem lie predominantly in the range "
     "0 < theta_s < 30 degrees",
     ClaimKind::Greater, 0.5, kNone, 0.0, "bound: 2 standard errors",
     "share of P(theta) at 60 < theta < 90, mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, angleShare60To90); }},

    // Fig. 8
    {"fig8.directional", 8, "Sec. III.C, para. 2",
     "high force-bearing clusters are more directional", ClaimKind::Greater, 0.0, kNone, 0.0,
     "bound: 2 standard errors",
     "|<cos^2 theta> - 1/3| of the contacts with f_n > f_cut minus that of all, mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, strongAnisotropyExcess); }},
    {"fig8.grows", 8, "Sec. III.C, para. 2",
     "the anisotropy grows with increasing f_cut (not shown here)", ClaimKind::Greater, 0.0, kNone,
     0.0, "bound: 2 standard errors", "anisotropy excess against f_cut", notMeasured},

    // Fig. 9
    {"fig9.share.mu0.5", 9, "Sec. III.D, para. 2; Fig. 9 caption",
     "we find 50% of contacts contribute approximately 80% to the average contact force",
     ClaimKind::Value, 0.80, kNone, 0.05, "half a unit of the last digit ('approximately 80%')",
     "share of sum f_n carried by the contacts above the f_cut that half the contacts exceed, "
     "mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, forceShareOfHalfTheContacts); }},
    {"fig9.share.mu0", 9, "Fig. 9 caption", "Packings for all mu exhibit similar behaviour.",
     ClaimKind::Value, 0.80, kNone, 0.05, "half a unit of the last digit", "the same at mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, forceShareOfHalfTheContacts); }},
    {"fig9.share.mu0.1", 9, "Fig. 9 caption", "Packings for all mu exhibit similar behaviour.",
     ClaimKind::Value, 0.80, kNone, 0.05, "half a unit of the last digit", "the same at mu = 0.1",
     [](const ReproductionData& d) { return friction(d, 0.1, forceShareOfHalfTheContacts); }},

    // Fig. 11
    {"fig11.monotonic", 11, "Sec. III.D, para. 4",
     "The network-averaged coordination number ... decreases monotonically from the bulk "
     "averaged coordination (f_cut = 0)",
     ClaimKind::Less, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "largest rise of z(f_cut) between neighbouring grid points, mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, largestCoordinationRise); }},
    {"fig11.z1.mu0", 11, "Sec. III.D, para. 4", "... to approximately z = 1", ClaimKind::Value, 1.0,
     kNone, 0.5, "half a unit of the last digit", "z at the largest f_cut of the grid, mu = 0",
     [](const ReproductionData& d) { return friction(d, 0.0, coordinationAtLargestFcut); }},
    {"fig11.z1.mu0.5", 11, "Sec. III.D, para. 4", "... to approximately z = 1", ClaimKind::Value,
     1.0, kNone, 0.5, "half a unit of the last digit", "the same at mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, coordinationAtLargestFcut); }},
    {"fig11.pairs", 11, "Sec. III.D, para. 4",
     "for f_cut > 2, the average size of particle clusters contributing are particle pairs",
     ClaimKind::Value, 2.0, kNone, 0.5, "half a unit of the last digit ('pairs': 2)",
     "mean cluster size of the sub-network at the first f_cut above 2, mu = 0.5",
     [](const ReproductionData& d) { return friction(d, 0.5, clusterSizeAbove2); }},

    // Fig. 12
    {"fig12.peak", 12, "Sec. III.B, para. 3",
     "Clearly, the frictionless packing has a higher first peak [of the contact points' g(r)]",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "largest g(r) at mu = 0 minus that at mu = 0.5",
     [](const ReproductionData&
            d) { return difference(friction(d, 0.0, rdfPeak), friction(d, 0.5, rdfPeak)); }},
    {"fig12.coordination", 12, "Sec. III.B, para. 3",
     "representative of the higher coordination of the frictionless packing compared with the "
     "frictional one",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "z_mean at mu = 0 minus z_mean at mu = 0.5",
     [](const ReproductionData&
            d) { return difference(friction(d, 0.0, zMean), friction(d, 0.5, zMean)); }},

    // Fig. 13
    {"fig13.depth", 13, "Sec. III.D, para. 5",
     "The number of large forces increases with depth giving a clear indication of the "
     "propagation of weight down the pile.",
     ClaimKind::Greater, 0.0, kNone, 0.0, "bound: 2 standard errors",
     "(lower - upper) / all of the bonds with F_n > 2 F̄ in the lower and upper half of the "
     "flat-base packing",
     largeForcesWithDepth},
};

}  // namespace

const std::vector<PaperClaim>& paperClaims() {
  static const std::vector<PaperClaim> claims(std::begin(kClaims), std::end(kClaims));
  return claims;
}

std::vector<ClaimResult> evaluateClaims(const ReproductionData& data) {
  std::vector<ClaimResult> out;
  for (const PaperClaim& claim : paperClaims()) {
    ClaimResult r;
    r.claim = &claim;
    r.ours = claim.ours(data);
    r.judgement = judgeClaim(claim.kind, claim.value, claim.upper, claim.tolerance, r.ours);
    std::string paper;
    switch (claim.kind) {
      case ClaimKind::Value:
        paper = "the paper's " + number(claim.value);
        break;
      case ClaimKind::Greater:
        paper = "the paper's > " + number(claim.value);
        break;
      case ClaimKind::Less:
        paper = "the paper's < " + number(claim.value);
        break;
      case ClaimKind::Range:
        paper = "the paper's " + number(claim.value) + " - " + number(claim.upper);
        break;
    }
    if (r.judgement.verdict == Verdict::NotComputed) {
      r.sentence = "not computed: " + r.ours.reason;
    } else {
      r.sentence = "ours " + number(r.ours.mean) + " +- " + number(r.ours.standardError) + " (" +
                   std::to_string(r.ours.seeds) + " seeds) against " + paper + ": ";
      if (r.judgement.verdict == Verdict::Agrees) {
        r.sentence += "agrees";
      } else {
        r.sentence +=
            "differs by " + (std::isfinite(r.judgement.deviationSe)
                                 ? number(std::abs(r.judgement.deviationSe)) + " standard errors"
                                 : std::string("more than the tolerance (standard error 0)"));
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace granular::analysis
