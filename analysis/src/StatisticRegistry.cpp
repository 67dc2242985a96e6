#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

const std::vector<const StatisticEntry*>& statisticEntries() {
  static const std::vector<const StatisticEntry*> entries = {
      GRANULAR_STATISTICS(GRANULAR_STATISTIC_ADDRESS, Statistic)};
  return entries;
}

const StatisticEntry* findStatistic(const std::string& name) {
  for (const StatisticEntry* entry : statisticEntries()) {
    if (name == entry->name) return entry;
  }
  return nullptr;
}

}  // namespace granular::analysis
