#include "granular/analysis/Warnings.hpp"

#include <iomanip>
#include <optional>
#include <sstream>
#include <utility>

namespace granular::analysis {

std::vector<std::string> statisticsWarnings(const schema::Statistics& stats, double mu) {
  std::vector<std::string> out;
  const std::size_t bulk = stats.packing.bulkParticles;
  if (bulk == 0) {
    out.emplace_back("bulk region is empty: phi_bulk, z_mean and the bulk statistics are null");
  } else if (bulk < kMinReliableBulkParticles) {
    out.push_back("bulk holds " + std::to_string(bulk) + " particles (fewer than " +
                  std::to_string(kMinReliableBulkParticles) + "): phi_bulk and z_mean unreliable");
  }
  const double z = stats.packing.zMeanNoRattlers;
  if (mu == 0.0 && bulk >= kMinReliableBulkParticles && z < kIsostaticFrictionless) {
    std::ostringstream msg;
    msg << std::setprecision(3) << "frictionless and below isostatic: z_mean_no_rattlers " << z
        << " < " << kIsostaticFrictionless
        << ", fewer contacts than a rigid frictionless packing has: the pile was still "
           "rearranging when it was stopped";
    out.push_back(msg.str());
  }
  const std::pair<const char*, const std::optional<schema::ForceDistribution>*> sets[] = {
      {"pfn", &stats.pfn},
      {"pfn_partial", &stats.pfnPartial},
      {"pft", &stats.pft},
      {"pfn_base", &stats.pfnBase},
      {"pfn_wall", &stats.pfnWall}};
  for (const auto& [name, slot] : sets) {
    if (!slot->has_value()) continue;
    const schema::ForceDistribution& d = **slot;
    if (!d.fit) {
      out.push_back(std::string(name) + " fit skipped: " + d.fitSkipped);
    } else if (!d.fit->converged) {
      out.push_back(std::string(name) + " fit did not converge (solver status " +
                    std::to_string(d.fit->solverStatus) + ")");
    }
  }
  return out;
}

}  // namespace granular::analysis
