#pragma once
/// Study-level statistics: mean and standard error over seeds, and side by side across a
/// swept parameter. What each statistic contributes is its sample() (Statistic.hpp), read as
/// it is by aggregateSeeds (the study results) and through flattenSample by aggregate (the
/// study plots); both take the mean and the standard error sqrt(sum (x - mean)^2 / (n - 1)) /
/// sqrt(n) of aggregateFields.

#include <utility>
#include <vector>

#include "granular/analysis/Statistic.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// Mean and standard error (aggregateFields under MissingValues::Skip) over the samples of every
/// scalar (packing scalars, fit parameters and their reduced chi-square) and every curve.
/// Curves go onto a common grid: the grid of the sample with the most points (the first such);
/// a sample whose grid differs is linearly interpolated onto it, and counts only at the grid
/// points inside its own range. NaN values are skipped. Keys are dotted result paths
/// ("packing.phi_bulk", "pfn.fit.beta", "pfn.p", "networks.coordination").
schema::StatisticsAggregate aggregate(const std::vector<schema::Statistics>& samples);

/// The scalars and curves of one sample for the study plots, from the same sample() fields the
/// study results aggregate: every number under its dotted result path ("packing.phi_bulk",
/// "pfn.fit.beta"; null ones NaN), every list a statistic marks along() a curve over its
/// sibling abscissa ("pfn.p" over "f").
FlatSample flattenSample(const schema::Statistics& s);

/// The seed aggregate of the job results of one parameter point, field by field in the order of
/// the first sample: a number (counts and yes/no flags too, the latter as 0/1) present and
/// finite in every sample becomes {mean, standard error (absent for n < 2), n}; a list of such
/// numbers of one length in every sample becomes pointwise means and standard errors; other
/// lists of one length recurse element by element; an object keeps the keys every sample has
/// and recurses; anything else is kept when every sample has the same text and is null when
/// they differ (lists of different lengths, a value missing in one sample). The packing block
/// is PackingScalarsStatistic::sample; the statistics block holds every registered statistic's
/// sample(), by name. No samples: both blocks null.
schema::SeedAggregate aggregateSeeds(const std::vector<schema::Statistics>& samples);

/// What the seed aggregation does with a number missing in some samples (NaN, null in the
/// results): NullTheField (the study results) makes the field null; Skip (the study plots)
/// aggregates the others (n counts them; no number at all: a NaN mean, n = 0).
enum class MissingValues { NullTheField, Skip };

/// The seed aggregate (as aggregateSeeds) of the fields of the samples.
schema::AggregatedField aggregateFields(const std::vector<const SampleField*>& samples,
                                        MissingValues missing = MissingValues::NullTheField);

/// Aggregates side by side across a swept parameter: groups[k] = (value, the statistics of its
/// seeds); the result is sorted by value.
schema::ParameterSweep sweep(
    const std::string& parameter,
    const std::vector<std::pair<double, std::vector<schema::Statistics>>>& groups);

/// sqrt(sum (x - mean)^2 / (n - 1)) / sqrt(n), the standard error of the mean of x (n >= 2).
double standardErrorOf(const std::vector<double>& x, double mean);

/// Linear interpolation of (x, y) at xi; NaN outside [x.front(), x.back()]. x ascending.
double interpolateLinear(const std::vector<double>& x, const std::vector<double>& y, double xi);

}  // namespace granular::analysis
