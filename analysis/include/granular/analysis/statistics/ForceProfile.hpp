#pragma once
/// force_profile: the mean normal contact force per depth slab (schema/statistics/ForceProfile).

#include "granular/analysis/Statistic.hpp"
#include "granular/schema/statistics/ForceProfile.hpp"

namespace granular::analysis {

/// Mean f_n = |F_n| / F̄ per horizontal slab of width slabWidth (the normalisation slabs of
/// the depth-normalised forces), over every pp/pf contact (not only the bulk), with its
/// standard error; F̄ is the mean |F_n| of the pp/pf set, as in pfn.
class ForceProfileStatistic : public Statistic<ForceProfileStatistic, schema::ForceProfile> {
 public:
  static constexpr const char* kName = schema::kForceProfileName;
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError unless slabWidth > 0.
  explicit ForceProfileStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// The profile from the lowest to the highest slab holding a contact; empty arrays when the
  /// packing has no pp/pf contact. Never std::nullopt.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return schema::forceProfileIn(s); }
  static const std::optional<Result>& slot(const schema::Statistics& s) {
    return schema::forceProfileIn(s);
  }
  /// force_profile.svg: mean f_n against height with its error bars.
  static void plot(const Result& profile, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& profile);

 private:
  double m_slabWidth;
};

}  // namespace granular::analysis
