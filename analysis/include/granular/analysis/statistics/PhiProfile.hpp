#pragma once
/// The packing-fraction profile phi(z) as a statistic (computed in the setup: it defines the
/// free surface and so the bulk region).

#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

/// phi(z) on bins of profileBinWidth (see phiProfile()).
class PhiProfileStatistic : public Statistic<PhiProfileStatistic, schema::PhiProfile> {
 public:
  static constexpr const char* kName = "phi_profile";
  static constexpr bool kTimed = false;
  /// Throws StatisticConfigError unless profileBinWidth > 0.
  explicit PhiProfileStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// The profile of the context; never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.phiProfile; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.phiProfile; }
  /// phi_profile.svg (with the bulk bounds of the packing scalars).
  static void plot(const Result& profile, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& profile);
};

}  // namespace granular::analysis
