#pragma once
/// Aggregation over seeds for /v1/studies/{id}/results, done generically on the result JSON:
/// every numeric leaf becomes {"mean", "stderr", "n"}, every numeric array of a common length
/// becomes {"mean": [...], "stderr": [...], "n"}; objects recurse over the keys all samples
/// share. Booleans count as 0/1 (the mean of "settled" is the settled fraction).

#include <boost/json/value.hpp>
#include <vector>

namespace granular::server {

/// Aggregates samples of the same shape (one per seed). Values that are not numeric and not
/// equal across samples become null. stderr = sample standard deviation / sqrt(n); null for n < 2.
boost::json::value aggregateSamples(const std::vector<const boost::json::value*>& samples);

}  // namespace granular::server
