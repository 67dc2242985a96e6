#pragma once
/// The one table of the statistics of a packing, in the order they are computed and written
/// into the job results' "statistics" block. Each entry X(id) names two functions that the
/// statistic defines in its own files:
///   const granular::analysis::StatisticEntry& idStatistic();  its math, plots and seed
///                                                             aggregation (analysis/)
///   const granular::schema::StatisticJsonEntry& idJson();     its JSON mapping (schema_json)
/// analysis/src/StatisticRegistry.cpp and schema/src/StatisticsJson.cpp expand this list into
/// the two halves of the registry. The packing scalars ("packing" block) are always computed
/// and are not in the list.

// clang-format off
#define GRANULAR_STATISTICS(X) \
  X(pfn)                       \
  X(pfnPartial)                \
  X(pft)                       \
  X(pfnBase)                   \
  X(pfnWall)                   \
  X(forceCorrelation)          \
  X(contactRdf)                \
  X(contactAngles)             \
  X(networks)                  \
  X(phiProfile)                \
  X(forceProfile)              \
  /* one line per statistic, above this one */
// clang-format on
