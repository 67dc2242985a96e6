#include "granular/analysis/statistics/PhiProfile.hpp"

#include "../PlotKit.hpp"

namespace granular::analysis {

PhiProfileStatistic::PhiProfileStatistic(const AnalysisConfig& config) : Statistic(config) {
  requirePositive("profileBinWidth", config.profileBinWidth);
}

std::optional<schema::PhiProfile> PhiProfileStatistic::compute(
    const PackingContext& context) const {
  return context.profile;
}

void PhiProfileStatistic::plot(const Result& profile, const PlotContext& context,
                               std::vector<Picture>& out) {
  out.push_back({kName, plotProfile(profile, context.stats.packing)});
}

const StatisticEntry& phiProfileStatistic() {
  static const StatisticEntry entry = entryOf<PhiProfileStatistic>();
  return entry;
}

SampleField PhiProfileStatistic::sample(const Result& profile) {
  SampleField o = SampleField::object();
  o.add("z", SampleField::numbers(profile.z));
  o.add("phi", SampleField::numbers(profile.phi).along("z"));
  o.add("bin_width", SampleField::number(profile.binWidth));
  return o;
}

}  // namespace granular::analysis
