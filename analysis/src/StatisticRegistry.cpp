#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

const std::vector<const StatisticEntry*>& statisticEntries() {
#define GRANULAR_STATISTIC_ENTRY(id) &id##Statistic(),
  static const std::vector<const StatisticEntry*> entries = {
      GRANULAR_STATISTICS(GRANULAR_STATISTIC_ENTRY)};
#undef GRANULAR_STATISTIC_ENTRY
  return entries;
}

const StatisticEntry* findStatistic(const std::string& name) {
  for (const StatisticEntry* entry : statisticEntries()) {
    if (name == entry->name) return entry;
  }
  return nullptr;
}

}  // namespace granular::analysis
