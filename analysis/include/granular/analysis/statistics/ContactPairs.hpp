#pragma once
/// Pair statistics of the bulk contact points: the force-force correlation F(r) (seed Eq. 4)
/// and the contact-point g(r) (seed Fig. 12), computed in one cell-list pass (PackingContext).

#include "granular/analysis/Statistic.hpp"

namespace granular::analysis {

/// Parameters of F(r) and g(r).
struct PairConfig {
  double rMax = 5.0;       ///< rMax [d]
  double binWidth = 0.05;  ///< rBinWidth [d]
  /// Reads and validates rMax and rBinWidth; throws StatisticConfigError.
  static PairConfig from(const AnalysisConfig& config);
};

/// F(r) of the normalised normal and tangential forces of the bulk contact points.
class ForceCorrelationStatistic
    : public Statistic<ForceCorrelationStatistic, schema::ForceCorrelation> {
 public:
  static constexpr const char* kName = "force_correlation";
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError on a bad rMax or rBinWidth.
  explicit ForceCorrelationStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// F(r); never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.forceCorrelation; }
  static const std::optional<Result>& slot(const schema::Statistics& s) {
    return s.forceCorrelation;
  }
  /// force_correlation.svg.
  static void plot(const Result& fc, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& fc);
};

/// Edge-corrected g(r) of the bulk contact points.
class ContactRdfStatistic : public Statistic<ContactRdfStatistic, schema::ContactRdf> {
 public:
  static constexpr const char* kName = "contact_rdf";
  static constexpr bool kTimed = true;
  /// Throws StatisticConfigError on a bad rMax or rBinWidth.
  explicit ContactRdfStatistic(const AnalysisConfig& config);
  using Statistic::compute;
  /// g(r); never empty.
  std::optional<Result> compute(const PackingContext& context) const;
  static std::optional<Result>& slot(schema::Statistics& s) { return s.contactRdf; }
  static const std::optional<Result>& slot(const schema::Statistics& s) { return s.contactRdf; }
  /// contact_rdf.svg.
  static void plot(const Result& rdf, const PlotContext& context, std::vector<Picture>& out);
  /// Its fields as its JSON mapping writes them (the seed aggregation's input).
  static SampleField sample(const Result& rdf);
};

}  // namespace granular::analysis
