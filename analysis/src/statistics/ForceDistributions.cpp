#include "granular/analysis/statistics/ForceDistributions.hpp"

#include <cmath>

#include "../Geometry.hpp"
#include "../PlotKit.hpp"
#include "granular/analysis/ForceLaw.hpp"

namespace granular::analysis {
namespace {

/// Histogram of a set's normalised forces with the fit.
/// fromFirstPopulatedBin: the set holds no force below a cut (the partial set).
schema::ForceDistribution distribution(const std::vector<double>& values, double meanForce,
                                       const std::string& normalisation,
                                       const HistogramConfig& config,
                                       bool fromFirstPopulatedBin = false) {
  schema::ForceDistribution d = forceHistogram(values, config.binWidth, config.fMax);
  d.meanForce = meanForce;
  d.normalisation = normalisation;
  ForceLawFitOptions options = config.fit;
  options.fromFirstPopulatedBin = fromFirstPopulatedBin;
  ForceLawFitAttempt attempt = fitForceLaw(d, options);
  d.fit = std::move(attempt.fit);
  d.fitSkipped = std::move(attempt.skipped);
  return d;
}

/// Bulk subset of one component of a normalised set.
std::vector<double> bulkValues(const NormalisedForces& set, const std::vector<double>& values) {
  std::vector<double> out;
  out.reserve(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (set.bulk[k]) out.push_back(values[k]);
  }
  return out;
}

/// "F/<F>(z)" for the periodic scenes, "F/<F>" for the cylinder.
std::string normalisationLabel(const PlotContext& context) {
  return context.packing.cell.scene == schema::SceneKind::Cylinder ? "F/<F>" : "F/<F>(z)";
}

}  // namespace

HistogramConfig HistogramConfig::from(const AnalysisConfig& config) {
  requirePositive("forceBinWidth", config.forceBinWidth);
  requirePositive("forceMax", config.forceMax);
  if (config.forceMax / config.forceBinWidth > 1e6)
    rejectConfig("forceMax", config.forceMax, "<= 1e6 forceBinWidth");
  requireNonNegative("fitMin", config.fitMin);
  if (!(std::isfinite(config.fitMax) && config.fitMax > config.fitMin))
    rejectConfig("fitMax", config.fitMax, "> fitMin");
  if (config.fitMinCount < 1) rejectConfig("fitMinCount", config.fitMinCount, ">= 1");
  if (config.fitMinSamples < 1) rejectConfig("fitMinSamples", config.fitMinSamples, ">= 1");
  if (config.fitMethod != FitMethod::Poisson && config.fitMethod != FitMethod::ChiSquare)
    rejectConfig("fitMethod", static_cast<int>(config.fitMethod), "poisson or chi2");
  HistogramConfig h;
  h.binWidth = config.forceBinWidth;
  h.fMax = config.forceMax;
  h.fit.method = config.fitMethod;
  h.fit.fitMin = config.fitMin;
  h.fit.fitMax = config.fitMax;
  h.fit.minCount = config.fitMinCount;
  h.fit.minSamples = static_cast<std::size_t>(config.fitMinSamples);
  return h;
}

std::optional<schema::ForceDistribution> PfnStatistic::compute(const PackingContext& c) const {
  return distribution(bulkValues(c.pp, c.pp.fn), c.pp.meanFn, c.pp.normalisation, m_histogram);
}

void PfnStatistic::plot(const Result& d, const PlotContext& context, std::vector<Picture>& out) {
  out.push_back(
      {kName, plotDistribution(
                  d, "normal force f#dn#u = " + normalisationLabel(context) + " (depth-normalised)",
                  "P(f#dn#u), bulk, all contacts")});
}

std::optional<schema::ForceDistribution> PfnPartialStatistic::compute(
    const PackingContext& c) const {
  const NormalisedForces partial =
      normalisedForces(c.packing, c.config, c.region, ContactSet::ParticleParticlePartial);
  schema::ForceDistribution d = distribution(bulkValues(partial, partial.fn), partial.meanFn,
                                             partial.normalisation, m_histogram, true);
  // what the cut F_n < m g left out of the bulk pp/pf contacts
  const double weight = c.packing.particleMass * c.packing.gravity;
  schema::PartialCut cut;
  std::size_t bulk = 0;
  double sum = 0.0;
  for (std::size_t k = 0; k < c.pp.contact.size(); ++k) {
    if (!c.pp.bulk[k]) continue;
    const double fn = norm(c.packing.contacts[c.pp.contact[k]].normalForce);
    ++bulk;
    sum += fn;
    if (fn < weight) ++cut.excluded;
  }
  if (bulk > 0) {
    cut.excludedFraction = static_cast<double>(cut.excluded) / static_cast<double>(bulk);
    if (weight > 0.0) cut.bulkMeanForce = sum / static_cast<double>(bulk) / weight;
  }
  d.partial = cut;
  return d;
}

void PfnPartialStatistic::plot(const Result& d, const PlotContext& context,
                               std::vector<Picture>& out) {
  out.push_back(
      {kName, plotDistribution(
                  d, "normal force f#dn#u = " + normalisationLabel(context) + " (depth-normalised)",
                  "P(f#dn#u), bulk, partial set F#dn#u #(2267) mg renormalised")});
}

std::optional<schema::ForceDistribution> PftStatistic::compute(const PackingContext& c) const {
  if (!(c.pp.meanFt > 0.0)) return std::nullopt;
  return distribution(bulkValues(c.pp, c.pp.ft), c.pp.meanFt, c.pp.normalisation, m_histogram);
}

void PftStatistic::plot(const Result& d, const PlotContext& context, std::vector<Picture>& out) {
  out.push_back({kName, plotDistribution(d,
                                         "tangential force f#dt#u = " +
                                             normalisationLabel(context) + " (depth-normalised)",
                                         "P(f#dt#u), bulk")});
}

std::optional<schema::ForceDistribution> PfnBaseStatistic::compute(const PackingContext& c) const {
  const NormalisedForces base = normalisedForces(c.packing, c.config, c.region, ContactSet::Base);
  if (base.fn.empty()) return std::nullopt;
  return distribution(base.fn, base.meanFn, base.normalisation, m_histogram);
}

void PfnBaseStatistic::plot(const Result& d, const PlotContext&, std::vector<Picture>& out) {
  out.push_back({kName, plotDistribution(d, "normal force on the base f#dn#u = F#dn#u/<F#dn#u>",
                                         "P(f#dn#u), base")});
}

std::optional<schema::ForceDistribution> PfnWallStatistic::compute(const PackingContext& c) const {
  if (c.packing.cell.scene != schema::SceneKind::Cylinder) return std::nullopt;
  const NormalisedForces wall =
      normalisedForces(c.packing, c.config, c.region, ContactSet::CylinderWall);
  if (wall.fn.empty()) return std::nullopt;
  return distribution(wall.fn, wall.meanFn, wall.normalisation, m_histogram);
}

void PfnWallStatistic::plot(const Result& d, const PlotContext&, std::vector<Picture>& out) {
  out.push_back({kName, plotDistribution(d, "normal force on the wall f#dn#u = F#dn#u/<F#dn#u>",
                                         "P(f#dn#u), side wall")});
}

const StatisticEntry& pfnStatistic() {
  static const StatisticEntry entry = entryOf<PfnStatistic>();
  return entry;
}
const StatisticEntry& pfnPartialStatistic() {
  static const StatisticEntry entry = entryOf<PfnPartialStatistic>();
  return entry;
}
const StatisticEntry& pftStatistic() {
  static const StatisticEntry entry = entryOf<PftStatistic>();
  return entry;
}
const StatisticEntry& pfnBaseStatistic() {
  static const StatisticEntry entry = entryOf<PfnBaseStatistic>();
  return entry;
}
const StatisticEntry& pfnWallStatistic() {
  static const StatisticEntry entry = entryOf<PfnWallStatistic>();
  return entry;
}

SampleField sampleDistribution(const schema::ForceDistribution& d) {
  SampleField o = SampleField::object();
  o.add("f", SampleField::numbers(d.f));
  o.add("p", SampleField::numbers(d.p).along("f"));
  if (d.fit) {
    const schema::ForceLawFit& fit = *d.fit;
    SampleField f = SampleField::object();
    f.add("method", SampleField::textOf(fit.method));
    f.add("a", SampleField::number(fit.a));
    f.add("b", SampleField::number(fit.b));
    f.add("beta", SampleField::number(fit.beta));
    SampleField errors = SampleField::object();
    errors.add("a", SampleField::number(fit.aStderr));
    errors.add("b", SampleField::number(fit.bStderr));
    errors.add("beta", SampleField::number(fit.betaStderr));
    f.add("stderr", std::move(errors));
    f.add("deviance_per_dof", SampleField::number(fit.deviancePerDof));
    f.add("reduced_chi_square", SampleField::number(fit.reducedChiSquare));
    f.add("dof", SampleField::count(fit.degreesOfFreedom));
    f.add("bins", SampleField::count(fit.bins));
    f.add("range", SampleField::numbers({fit.fMin, fit.fMax}));
    f.add("converged", SampleField::flag(fit.converged));
    f.add("solver_status", SampleField::number(static_cast<double>(fit.solverStatus)));
    f.add("evaluations", SampleField::count(fit.evaluations));
    o.add("fit", std::move(f));
  } else {
    o.add("fit", SampleField{});
    o.add("fit_skipped", SampleField::textOf(d.fitSkipped));
  }
  o.add("p_stderr", SampleField::numbers(d.pStderr));
  o.add("counts", SampleField::counts(d.counts));
  o.add("bin_width", SampleField::number(d.binWidth));
  o.add("samples", SampleField::count(d.samples));
  o.add("overflow", SampleField::count(d.overflow));
  o.add("mean_force", SampleField::number(d.meanForce));
  o.add("mean_normalised", SampleField::number(d.meanNormalised));
  o.add("normalisation", SampleField::textOf(d.normalisation));
  if (d.partial) {
    SampleField partial = SampleField::object();
    partial.add("excluded", SampleField::count(d.partial->excluded));
    partial.add("excluded_fraction", SampleField::number(d.partial->excludedFraction));
    partial.add("bulk_mean_force", SampleField::number(d.partial->bulkMeanForce));
    o.add("partial", std::move(partial));
  }
  return o;
}

}  // namespace granular::analysis
