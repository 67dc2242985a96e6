#pragma once
/// Study-level statistics: mean and standard error over seeds, and side by side across a
/// swept parameter. What each statistic contributes is its flatten() (Statistic.hpp).

#include <utility>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// Mean and standard error (sample standard deviation / sqrt(n)) over the samples of every
/// scalar (packing scalars, fit parameters and their reduced chi-square) and every curve.
/// Curves go onto a common grid: the grid of the sample with the most points (the first such);
/// a sample whose grid differs is linearly interpolated onto it, and counts only at the grid
/// points inside its own range. NaN values are skipped. Keys are dotted result paths
/// ("packing.phi_bulk", "pfn.fit.beta", "pfn.p", "networks.coordination").
schema::StatisticsAggregate aggregate(const std::vector<schema::Statistics>& samples);

/// Aggregates side by side across a swept parameter: groups[k] = (value, the statistics of its
/// seeds); the result is sorted by value.
schema::ParameterSweep sweep(
    const std::string& parameter,
    const std::vector<std::pair<double, std::vector<schema::Statistics>>>& groups);

/// Linear interpolation of (x, y) at xi; NaN outside [x.front(), x.back()]. x ascending.
double interpolateLinear(const std::vector<double>& x, const std::vector<double>& y, double xi);

}  // namespace granular::analysis
