#include "granular/analysis/AnalysisConfig.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

void rejectConfig(const char* field, double value, const char* rule) {
  std::ostringstream message;
  message << "AnalysisConfig: " << field << " = " << value << " must be " << rule;
  throw StatisticConfigError(field, message.str());
}

void requirePositive(const char* field, double value) {
  if (!(std::isfinite(value) && value > 0.0)) rejectConfig(field, value, "> 0");
}

void requireNonNegative(const char* field, double value) {
  if (!(std::isfinite(value) && value >= 0.0)) rejectConfig(field, value, ">= 0");
}

bool StatisticsSelection::wants(const std::string& name) const {
  return !names || names->count(name) > 0;
}

StatisticsSelection StatisticsSelection::all() { return StatisticsSelection{}; }

StatisticsSelection StatisticsSelection::none() {
  StatisticsSelection s;
  s.names.emplace();
  return s;
}

StatisticsSelection StatisticsSelection::fromNames(const std::vector<std::string>& names) {
  StatisticsSelection s = none();
  for (const std::string& name : names) {
    if (!findStatistic(name))
      throw std::invalid_argument("AnalysisConfig: statistic \"" + name + "\" is unknown");
    s.names->insert(name);
  }
  return s;
}

std::vector<double> AnalysisConfig::defaultFcutGrid() {
  std::vector<double> grid;
  for (int k = 0; k <= 50; ++k) grid.push_back(0.1 * k);
  return grid;
}

void AnalysisConfig::validate() const {
  // the parameters of the setup (bulk region, normalisation) and of the pictures
  requirePositive("slabWidth", slabWidth);
  requireNonNegative("bulkMarginBase", bulkMarginBase);
  requireNonNegative("bulkMarginTop", bulkMarginTop);
  requireNonNegative("bulkMarginWall", bulkMarginWall);
  requirePositive("profileBinWidth", profileBinWidth);
  if (!(surfacePhiFraction > 0.0 && surfacePhiFraction < 1.0))
    rejectConfig("surfacePhiFraction", surfacePhiFraction, "in (0, 1)");
  if (rattlerMinContacts < 0) rejectConfig("rattlerMinContacts", rattlerMinContacts, ">= 0");
  if (!(coulombTolerance > 0.0 && coulombTolerance <= 1.0))
    rejectConfig("coulombTolerance", coulombTolerance, "in (0, 1]");
  requirePositive("sliceThickness", sliceThickness);
  requireNonNegative("networkPictureCut", networkPictureCut);
  // each statistic's own
  for (const StatisticEntry* entry : statisticEntries()) entry->validate(*this);
}

}  // namespace granular::analysis
