#pragma once
/// Statistics of the bulk pp/pf contact network: P(theta) of the bond directions (seed Figs. 7,
/// 8) and the strong/weak networks against f_cut (seed Figs. 9, 11).

#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

/// P(theta) of every bulk pp/pf contact and of those with f_n > fcut.
class ContactAnglesStatistic : public Statistic<ContactAnglesStatistic, schema::ContactAngles> {
 public:
  static constexpr const char* kName = "contact_angles";
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError unless fcut >= 0 and angleBinWidthDeg divides 90.
  explicit ContactAnglesStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// P(theta); never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.contactAngles; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.contactAngles; }
  /// contact_angles.svg.
  static void plot(const Result& a, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& a);

 private:
  double m_fcut;
  double m_binWidthDeg;
};

/// The sub-networks f_n > f_cut for each f_cut of fcutGrid.
class NetworksStatistic : public Statistic<NetworksStatistic, schema::ForceNetworks> {
 public:
  static constexpr const char* kName = "networks";
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError on an empty fcutGrid or a negative threshold in it.
  explicit NetworksStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// The network statistics; never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.networks; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.networks; }
  /// networks.svg.
  static void plot(const Result& n, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& n);

 private:
  std::vector<double> m_fcutGrid;
};

}  // namespace granular::analysis
