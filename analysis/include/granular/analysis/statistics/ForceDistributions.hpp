#pragma once
/// The P(f) statistics: histograms of normalised contact forces with the fit of seed Eq. 1,
/// bulk pp/pf contacts (pfn, pfn_partial, pft), the base (pfn_base) and the cylinder wall
/// (pfn_wall).

#include "granular/analysis/ForceLaw.hpp"
#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

/// Parameters of a P(f) histogram and its fit.
struct HistogramConfig {
  double binWidth = 0.1;   ///< forceBinWidth [f]
  double fMax = 8.0;       ///< forceMax [f]
  ForceLawFitOptions fit;  ///< fitMethod, fitMin, fitMax, fitMinCount, fitMinSamples
  /// Reads and validates forceBinWidth, forceMax, fitMethod, fitMin, fitMax, fitMinCount,
  /// fitMinSamples; throws StatisticConfigError naming the field and value.
  static HistogramConfig from(const AnalysisConfig& config);
};

/// The fields of a P(f) as its JSON mapping writes them (the seed aggregation's input).
SampleField sampleDistribution(const schema::ForceDistribution& d);

/// A P(f) statistic: Which picks the contact set and component (see the classes below).
template <class Which>
class ForceDistributionStatistic : public Statistic<Which, schema::ForceDistribution> {
 public:
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError on a bad histogram parameter.
  explicit ForceDistributionStatistic(const AnalysisConfig& config)
      : Statistic<Which, schema::ForceDistribution>(config),
        m_histogram(HistogramConfig::from(config)) {}
  /// sampleDistribution.
  static SampleField sample(const schema::ForceDistribution& d) { return sampleDistribution(d); }

 protected:
  HistogramConfig m_histogram;
};

/// P(f_n) of the bulk pp/pf contacts, depth-normalised (periodic) or by the set mean.
class PfnStatistic : public ForceDistributionStatistic<PfnStatistic> {
 public:
  static constexpr const char* kName = "pfn";
  using ForceDistributionStatistic::ForceDistributionStatistic;
  using Statistic::compute;
  /// The histogram with its fit; never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.pfn; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.pfn; }
  /// pfn.svg.
  static void plot(const Result& d, const PlotContext& context, std::vector<Picture>& out);
};

/// P(f_n) of the bulk pp/pf contacts with |F_n| >= m g, renormalised over that set.
class PfnPartialStatistic : public ForceDistributionStatistic<PfnPartialStatistic> {
 public:
  static constexpr const char* kName = "pfn_partial";
  using ForceDistributionStatistic::ForceDistributionStatistic;
  using Statistic::compute;
  /// The histogram with its fit; never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.pfnPartial; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.pfnPartial; }
  /// pfn_partial.svg.
  static void plot(const Result& d, const PlotContext& context, std::vector<Picture>& out);
};

/// P(f_t) of the bulk pp/pf contacts; empty when no contact carries a tangential force.
class PftStatistic : public ForceDistributionStatistic<PftStatistic> {
 public:
  static constexpr const char* kName = "pft";
  using ForceDistributionStatistic::ForceDistributionStatistic;
  using Statistic::compute;
  /// The histogram with its fit, or std::nullopt when the mean |F_t| is 0.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.pft; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.pft; }
  /// pft.svg.
  static void plot(const Result& d, const PlotContext& context, std::vector<Picture>& out);
};

/// P(f_n) on the base: pw contacts with the flat base and pf contacts (rough base), f = F / F̄.
class PfnBaseStatistic : public ForceDistributionStatistic<PfnBaseStatistic> {
 public:
  static constexpr const char* kName = "pfn_base";
  using ForceDistributionStatistic::ForceDistributionStatistic;
  using Statistic::compute;
  /// The histogram with its fit, or std::nullopt without base contacts.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.pfnBase; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.pfnBase; }
  /// pfn_base.svg.
  static void plot(const Result& d, const PlotContext& context, std::vector<Picture>& out);
};

/// P(f_n) on the cylinder wall, f = F / F̄; only for the cylinder.
class PfnWallStatistic : public ForceDistributionStatistic<PfnWallStatistic> {
 public:
  static constexpr const char* kName = "pfn_wall";
  using ForceDistributionStatistic::ForceDistributionStatistic;
  using Statistic::compute;
  /// The histogram with its fit, or std::nullopt (not a cylinder, no wall contacts).
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.pfnWall; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.pfnWall; }
  /// pfn_wall.svg.
  static void plot(const Result& d, const PlotContext& context, std::vector<Picture>& out);
};

}  // namespace granular::analysis
