#include "granular/analysis/statistics/ContactPairs.hpp"

#include "../PlotKit.hpp"

namespace granular::analysis {

PairConfig PairConfig::from(const AnalysisConfig& config) {
  requirePositive("rMax", config.rMax);
  requirePositive("rBinWidth", config.rBinWidth);
  if (config.rBinWidth > config.rMax) rejectConfig("rBinWidth", config.rBinWidth, "<= rMax");
  if (config.rMax / config.rBinWidth > 1e5)
    rejectConfig("rBinWidth", config.rBinWidth, ">= rMax / 1e5");
  return PairConfig{config.rMax, config.rBinWidth};
}

ForceCorrelationStatistic::ForceCorrelationStatistic(const AnalysisConfig& config)
    : Statistic(config) {
  PairConfig::from(config);
}

std::optional<schema::ForceCorrelation> ForceCorrelationStatistic::compute(
    const PackingContext& context) const {
  return context.pairs().forceCorrelation;
}

void ForceCorrelationStatistic::plot(const Result& fc, const PlotContext&,
                                     std::vector<Picture>& out) {
  out.push_back({kName, plotForceCorrelation(fc)});
}

ContactRdfStatistic::ContactRdfStatistic(const AnalysisConfig& config) : Statistic(config) {
  PairConfig::from(config);
}

std::optional<schema::ContactRdf> ContactRdfStatistic::compute(
    const PackingContext& context) const {
  return context.pairs().contactRdf;
}

void ContactRdfStatistic::plot(const Result& rdf, const PlotContext&, std::vector<Picture>& out) {
  out.push_back({kName, plotRdf(rdf)});
}

const StatisticEntry& forceCorrelationStatistic() {
  static const StatisticEntry entry = entryOf<ForceCorrelationStatistic>();
  return entry;
}
const StatisticEntry& contactRdfStatistic() {
  static const StatisticEntry entry = entryOf<ContactRdfStatistic>();
  return entry;
}

SampleField ForceCorrelationStatistic::sample(const Result& fc) {
  SampleField o = SampleField::object();
  o.add("r", SampleField::numbers(fc.r));
  o.add("normal", SampleField::numbers(fc.normal).along("r"));
  o.add("tangential", SampleField::numbers(fc.tangential).along("r"));
  o.add("pairs", SampleField::counts(fc.pairs));
  o.add("bin_width", SampleField::number(fc.binWidth));
  return o;
}

SampleField ContactRdfStatistic::sample(const Result& rdf) {
  SampleField o = SampleField::object();
  o.add("r", SampleField::numbers(rdf.r));
  o.add("g", SampleField::numbers(rdf.g).along("r"));
  o.add("bin_width", SampleField::number(rdf.binWidth));
  o.add("points", SampleField::count(rdf.points));
  o.add("density", SampleField::number(rdf.density));
  o.add("method", SampleField::textOf(rdf.method));
  return o;
}

}  // namespace granular::analysis
