#pragma once
/// A statistic of a packing is a class: a validated config (built from AnalysisConfig),
/// compute(const Packing&) returning its typed result, its pictures and its part of the seed
/// aggregation; entryOf<S>() turns it into the type-erased StatisticEntry that the one table
/// (schema/StatisticList.hpp, expanded in StatisticRegistry.cpp) lists. Its JSON mapping is the
/// other half of its registration (schema/StatisticJson.hpp).

#include <cstddef>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/AnalysisConfig.hpp"
#include "granular/analysis/PairStatistics.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/Packing.hpp"
#include "granular/schema/StatisticList.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// A bad statistic parameter: field() names it, what() says "AnalysisConfig: rMax = -1 must be
/// > 0" (the value and the rule).
class StatisticConfigError : public schema::LabelledError<std::invalid_argument> {
 public:
  using LabelledError::LabelledError;
  /// The AnalysisConfig member at fault.
  const std::string& field() const noexcept { return label(); }
};

/// Throws StatisticConfigError "AnalysisConfig: FIELD = VALUE must be RULE".
[[noreturn]] void rejectConfig(const char* field, double value, const char* rule);
/// Throws unless value is finite and > 0.
void requirePositive(const char* field, double value);
/// Throws unless value is finite and >= 0.
void requireNonNegative(const char* field, double value);

/// What every statistic of one packing shares, computed once by analyse(): the contacts' ends as
/// particle indices, the profile phi(z), the bulk region and the normalised particle-particle
/// forces; the pair statistics F(r) and g(r) on first use (one pass for both).
class PackingContext {
 public:
  /// Throws std::invalid_argument on a bad config or an inconsistent packing.
  PackingContext(const schema::Packing& packing, const AnalysisConfig& config);

  /// Index into Packing::particles of contact k's particle j for a wall contact.
  static constexpr std::size_t kNoParticle = static_cast<std::size_t>(-1);

  const schema::Packing& packing;
  const AnalysisConfig& config;
  std::vector<std::size_t> endI;  ///< particle index of each contact's i
  std::vector<std::size_t> endJ;  ///< particle index of each contact's j, kNoParticle for walls
  schema::PhiProfile profile;     ///< phi(z), bins of config.profileBinWidth
  BulkRegion region;              ///< the bulk region
  NormalisedForces pp;            ///< the pp/pf contacts, depth-normalised where periodic

  /// F(r) and g(r) of the bulk contact points (those config.compute asks for, at least one).
  const PairStatistics& pairs() const;

 private:
  mutable std::optional<PairStatistics> m_pairs;
};

/// What a statistic's pictures may use.
struct PlotContext {
  const schema::Packing& packing;
  const schema::Statistics& stats;
  const AnalysisConfig& config;
};

/// One sample's scalars and curves under their dotted result paths ("packing.phi_bulk",
/// "pfn.p"), as the study plots read them: made from the sample() fields by flattenSample
/// (Aggregate.hpp), every number a scalar, every list marked along() a curve.
struct FlatSample {
  /// A curve: its abscissa's name and values.
  struct Curve {
    std::string xName;
    std::vector<double> x, y;
  };
  std::map<std::string, double> scalars;
  std::map<std::string, Curve> curves;
};

/// One field of one sample as the seed aggregation reads it (aggregateSeeds, Aggregate.hpp): a
/// number, a text, a list or an object of fields in the order of the job results; Missing
/// stands for a value the results hold as null (a non-finite number).
struct SampleField {
  struct Member;
  /// What the field holds.
  enum class Kind { Missing, Number, Text, List, Object };
  Kind kind = Kind::Missing;
  double value = schema::kNotANumber;  ///< Number
  std::string text;                    ///< Text
  std::vector<SampleField> items;      ///< List
  std::vector<Member> members;         ///< Object, in order
  /// List: the sibling list of the same object that is its abscissa, so that the study plots
  /// see a curve (e.g. "f" for pfn.p); "" for a list that is no curve.
  std::string axis;

  /// A number; Missing when v is not finite.
  static SampleField number(double v);
  /// A count.
  static SampleField count(std::size_t v);
  /// A yes/no value, counted as 1/0 (its mean is a fraction).
  static SampleField flag(bool v);
  /// A text.
  static SampleField textOf(std::string v);
  /// A list of numbers (non-finite ones Missing).
  static SampleField numbers(const std::vector<double>& v);
  /// A list of counts.
  static SampleField counts(const std::vector<std::size_t>& v);
  /// An empty object.
  static SampleField object();
  /// Appends the member key (an Object's) and returns it.
  SampleField& add(std::string key, SampleField field);
  /// This list as a curve over its sibling list `abscissa` (see axis).
  SampleField along(std::string abscissa) &&;
};

/// One member of an Object field (a struct, not a std::pair: a pair of an incomplete type is
/// refused by clang's standard-library checks).
struct SampleField::Member {
  std::string key;
  SampleField value;
};

/// A registered statistic, type-erased (see entryOf).
struct StatisticEntry {
  const char* name;  ///< its result name ("pfn")
  bool timed;        ///< analyse() records its time (false: it is computed in the setup)
  /// Throws StatisticConfigError on a bad value of a parameter it uses.
  void (*validate)(const AnalysisConfig& config);
  /// Computes it and stores it in stats (left empty when it does not apply to the packing).
  void (*compute)(const PackingContext& context, schema::Statistics& stats);
  /// Appends its pictures when context.stats holds it.
  void (*draw)(const PlotContext& context, std::vector<Picture>& pictures);
  /// Adds block[name] = its fields, named and ordered as in the job results, when stats holds
  /// it (the input of aggregateSeeds).
  void (*sample)(const schema::Statistics& stats, SampleField& block);
};

/// Base of a statistic class Derived with result type ResultT: keeps the whole config for
/// compute(const Packing&), which builds the shared context and calls
/// Derived::compute(const PackingContext&).
template <class Derived, class ResultT>
class Statistic {
 public:
  using Result = ResultT;
  /// The statistic of one packing on its own (std::nullopt when it does not apply).
  std::optional<Result> compute(const schema::Packing& packing) const {
    const PackingContext context(packing, m_analysis);
    return static_cast<const Derived&>(*this).compute(context);
  }

 protected:
  explicit Statistic(const AnalysisConfig& config) : m_analysis(config) {}
  AnalysisConfig m_analysis;
};

/// The entry of a statistic class S, which has: S::kName, S::kTimed, a constructor from
/// AnalysisConfig that validates (StatisticConfigError), std::optional<Result>
/// compute(const PackingContext&) const, static slot(Statistics&) / slot(const Statistics&)
/// (where its result lives), static plot(const Result&, const PlotContext&,
/// std::vector<Picture>&) and static sample(const Result&) -> SampleField (its fields as its
/// JSON mapping writes them, its curves marked with along(); the one view of it that the seed
/// aggregation reads, for the study results and the study plots alike).
template <class S>
StatisticEntry entryOf() {
  return StatisticEntry{S::kName,
                        S::kTimed,
                        [](const AnalysisConfig& config) { static_cast<void>(S{config}); },
                        [](const PackingContext& context, schema::Statistics& stats) {
                          S::slot(stats) = S{context.config}.compute(context);
                        },
                        [](const PlotContext& context, std::vector<Picture>& pictures) {
                          if (const auto& result = S::slot(context.stats))
                            S::plot(*result, context, pictures);
                        },
                        [](const schema::Statistics& stats, SampleField& block) {
                          if (const auto& result = S::slot(stats))
                            block.add(S::kName, S::sample(*result));
                        }};
}

#define GRANULAR_DECLARE_STATISTIC(id, half) const StatisticEntry& id##half();
GRANULAR_STATISTICS(GRANULAR_DECLARE_STATISTIC, Statistic)
#undef GRANULAR_DECLARE_STATISTIC

/// Every registered statistic, in the order of schema/StatisticList.hpp.
const std::vector<const StatisticEntry*>& statisticEntries();

/// The registered statistic of that name, or nullptr.
const StatisticEntry* findStatistic(const std::string& name);

}  // namespace granular::analysis
