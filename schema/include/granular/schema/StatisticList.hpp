#pragma once
/// The one table of the statistics of a packing, in the order they are computed and written
/// into the job results' "statistics" block. Each entry X(id, half) names two functions that the
/// statistic defines in its own files:
///   const granular::analysis::StatisticEntry& idStatistic();  its math, plots and seed
///                                                             aggregation (analysis/)
///   const granular::schema::StatisticJsonEntry& idJson();     its JSON mapping (schema_json)
/// analysis/src/StatisticRegistry.cpp and schema/src/StatisticsJson.cpp expand this list into
/// the two halves of the registry: GRANULAR_STATISTICS(GRANULAR_STATISTIC_ADDRESS, Statistic)
/// and GRANULAR_STATISTICS(GRANULAR_STATISTIC_ADDRESS, Json). The packing scalars ("packing" block)
/// are always computed and are not in the list.

// clang-format off
#define GRANULAR_STATISTICS(X, half) \
  X(pfn, half)                 \
  X(pfnPartial, half)          \
  X(pft, half)                 \
  X(pfnBase, half)             \
  X(pfnWall, half)             \
  X(forceCorrelation, half)    \
  X(contactRdf, half)          \
  X(contactAngles, half)       \
  X(networks, half)            \
  X(phiProfile, half)          \
  X(forceProfile, half)        \
  /* one line per statistic, above this one */
// clang-format on

/// One entry of a registry half: the address of `id##half()`, e.g. &pfnStatistic(), &pfnJson().
#define GRANULAR_STATISTIC_ADDRESS(id, half) &id##half(),
