#include "granular/analysis/AnalysisConfig.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace granular::analysis {
namespace {

[[noreturn]] void reject(const char* name, double value, const char* rule) {
  std::ostringstream message;
  message << "AnalysisConfig: " << name << " = " << value << " must be " << rule;
  throw std::invalid_argument(message.str());
}

void requirePositive(const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) reject(name, value, "> 0");
}

void requireNonNegative(const char* name, double value) {
  if (!(std::isfinite(value) && value >= 0.0)) reject(name, value, ">= 0");
}

}  // namespace

StatisticsSelection StatisticsSelection::all() { return StatisticsSelection{}; }

StatisticsSelection StatisticsSelection::none() {
  StatisticsSelection s;
  s.phiProfile = s.pfn = s.pfnPartial = s.pft = s.pfnBase = s.pfnWall = false;
  s.forceCorrelation = s.contactRdf = s.contactAngles = s.networks = false;
  return s;
}

StatisticsSelection StatisticsSelection::fromNames(const std::vector<std::string>& names) {
  StatisticsSelection s = none();
  for (const std::string& name : names) {
    if (name == "phi_profile")
      s.phiProfile = true;
    else if (name == "pfn")
      s.pfn = true;
    else if (name == "pfn_partial")
      s.pfnPartial = true;
    else if (name == "pft")
      s.pft = true;
    else if (name == "pfn_base")
      s.pfnBase = true;
    else if (name == "pfn_wall")
      s.pfnWall = true;
    else if (name == "force_correlation")
      s.forceCorrelation = true;
    else if (name == "contact_rdf")
      s.contactRdf = true;
    else if (name == "contact_angles")
      s.contactAngles = true;
    else if (name == "networks")
      s.networks = true;
    else
      throw std::invalid_argument("AnalysisConfig: statistic \"" + name + "\" is unknown");
  }
  return s;
}

std::vector<double> AnalysisConfig::defaultFcutGrid() {
  std::vector<double> grid;
  for (int k = 0; k <= 50; ++k) grid.push_back(0.1 * k);
  return grid;
}

void AnalysisConfig::validate() const {
  requirePositive("slabWidth", slabWidth);
  requireNonNegative("bulkMarginBase", bulkMarginBase);
  requireNonNegative("bulkMarginTop", bulkMarginTop);
  requireNonNegative("bulkMarginWall", bulkMarginWall);
  requirePositive("forceBinWidth", forceBinWidth);
  requirePositive("forceMax", forceMax);
  if (forceMax / forceBinWidth > 1e6) reject("forceMax", forceMax, "<= 1e6 forceBinWidth");
  requireNonNegative("fitMin", fitMin);
  if (!(std::isfinite(fitMax) && fitMax > fitMin)) reject("fitMax", fitMax, "> fitMin");
  if (fitMinCount < 1) reject("fitMinCount", fitMinCount, ">= 1");
  requireNonNegative("fcut", fcut);
  if (fcutGrid.empty()) reject("fcutGrid.size", 0, ">= 1");
  for (double f : fcutGrid) requireNonNegative("fcutGrid[]", f);
  requirePositive("rMax", rMax);
  requirePositive("rBinWidth", rBinWidth);
  if (rBinWidth > rMax) reject("rBinWidth", rBinWidth, "<= rMax");
  if (rMax / rBinWidth > 1e5) reject("rBinWidth", rBinWidth, ">= rMax / 1e5");
  requirePositive("angleBinWidthDeg", angleBinWidthDeg);
  const double angleBins = 90.0 / angleBinWidthDeg;
  if (std::abs(angleBins - std::round(angleBins)) > 1e-9)
    reject("angleBinWidthDeg", angleBinWidthDeg, "a divisor of 90");
  requirePositive("profileBinWidth", profileBinWidth);
  if (!(surfacePhiFraction > 0.0 && surfacePhiFraction < 1.0))
    reject("surfacePhiFraction", surfacePhiFraction, "in (0, 1)");
  if (rattlerMinContacts < 0) reject("rattlerMinContacts", rattlerMinContacts, ">= 0");
  if (!(coulombTolerance > 0.0 && coulombTolerance <= 1.0))
    reject("coulombTolerance", coulombTolerance, "in (0, 1]");
  requirePositive("sliceThickness", sliceThickness);
  requireNonNegative("networkPictureCut", networkPictureCut);
}

}  // namespace granular::analysis
