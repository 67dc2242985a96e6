#pragma once
/// The packing scalars (the job results' "packing" block): always computed, before the
/// registered statistics, from the shared context.

#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

/// n, the bulk packing fraction (exact sphere-slab volumes inside the bulk region over its
/// volume), the mean contact number of the bulk mobile particles with and without rattlers
/// (mobile particles with fewer than rattlerMinContacts contacts, removed iteratively: the
/// k-core of the contact graph), the fraction of loaded contacts at the Coulomb limit
/// (|F_t| >= coulombTolerance mu |F_n|), the height of the free surface, the contact counts,
/// the bulk bounds, and the mean and largest overlap of the pp/pf contacts [d].
schema::PackingScalars packingScalars(const PackingContext& context);

/// The packing scalars as a statistic class (config: rattlerMinContacts >= 0, coulombTolerance
/// in (0, 1]).
class PackingScalarsStatistic : public Statistic<PackingScalarsStatistic, schema::PackingScalars> {
 public:
  static constexpr const char* kName = "packing";
  /// Throws StatisticConfigError on a bad rattlerMinContacts or coulombTolerance.
  explicit PackingScalarsStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// packingScalars(context); never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& scalars);
};

}  // namespace granular::analysis
