#include "granular/analysis/Aggregate.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "granular/analysis/Statistic.hpp"
#include "granular/analysis/statistics/PackingScalars.hpp"

namespace granular::analysis {
namespace {

using Curve = FlatSample::Curve;

/// Scalars and curves of one sample: the packing scalars and every registered statistic's.
FlatSample flatten(const schema::Statistics& s) {
  FlatSample out;
  PackingScalarsStatistic::flatten(s.packing, out);
  for (const StatisticEntry* entry : statisticEntries()) entry->flatten(s, out);
  return out;
}

/// Accumulates mean and standard error of values, NaN skipped.
schema::AggregatedScalar meanAndError(const std::vector<double>& values) {
  schema::AggregatedScalar out;
  std::vector<double> finite;
  for (double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  out.samples = finite.size();
  if (finite.empty()) return out;
  const double n = static_cast<double>(finite.size());
  out.mean = std::accumulate(finite.begin(), finite.end(), 0.0) / n;
  if (finite.size() >= 2) {
    double ss = 0.0;
    for (double v : finite) ss += (v - out.mean) * (v - out.mean);
    out.standardError = std::sqrt(ss / (n - 1.0) / n);
  }
  return out;
}

}  // namespace

double interpolateLinear(const std::vector<double>& x, const std::vector<double>& y, double xi) {
  if (x.empty() || x.size() != y.size()) return schema::kNotANumber;
  if (x.size() == 1) return xi == x.front() ? y.front() : schema::kNotANumber;
  const double tolerance = 1e-9 * std::max(1.0, std::abs(x.back() - x.front()));
  if (xi < x.front() - tolerance || xi > x.back() + tolerance) return schema::kNotANumber;
  auto it = std::upper_bound(x.begin(), x.end(), xi);
  if (it == x.begin()) return y.front();
  if (it == x.end()) return y.back();
  const auto k = static_cast<std::size_t>(it - x.begin());
  const double t = (xi - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

schema::StatisticsAggregate aggregate(const std::vector<schema::Statistics>& samples) {
  schema::StatisticsAggregate out;
  out.samples = samples.size();
  std::vector<FlatSample> flat;
  flat.reserve(samples.size());
  for (const schema::Statistics& s : samples) flat.push_back(flatten(s));

  std::map<std::string, std::vector<double>> scalarValues;
  for (const FlatSample& f : flat) {
    for (const auto& [name, value] : f.scalars) scalarValues[name].push_back(value);
  }
  for (const auto& [name, values] : scalarValues) out.scalars[name] = meanAndError(values);

  std::map<std::string, std::vector<const Curve*>> curves;
  for (const FlatSample& f : flat) {
    for (const auto& [name, curve] : f.curves) curves[name].push_back(&curve);
  }
  for (const auto& [name, list] : curves) {
    // the common grid: the sample with the most points
    const Curve* grid = list.front();
    for (const Curve* c : list) {
      if (c->x.size() > grid->x.size()) grid = c;
    }
    schema::AggregatedCurve agg;
    agg.xName = grid->xName;
    agg.x = grid->x;
    for (std::size_t k = 0; k < grid->x.size(); ++k) {
      std::vector<double> values;
      for (const Curve* c : list) {
        values.push_back(c->x == grid->x ? c->y[k] : interpolateLinear(c->x, c->y, grid->x[k]));
      }
      const schema::AggregatedScalar point = meanAndError(values);
      agg.mean.push_back(point.mean);
      agg.standardError.push_back(point.standardError);
      agg.samples.push_back(point.samples);
    }
    out.curves[name] = std::move(agg);
  }
  return out;
}

schema::ParameterSweep sweep(
    const std::string& parameter,
    const std::vector<std::pair<double, std::vector<schema::Statistics>>>& groups) {
  std::vector<std::size_t> order(groups.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return groups[a].first < groups[b].first; });
  schema::ParameterSweep out;
  out.parameter = parameter;
  for (std::size_t k : order) {
    out.values.push_back(groups[k].first);
    out.aggregates.push_back(aggregate(groups[k].second));
  }
  return out;
}

}  // namespace granular::analysis
