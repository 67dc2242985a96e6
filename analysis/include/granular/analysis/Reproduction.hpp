#pragma once
/// The reproduction of Silbert, Grest & Landry 2002 ("the paper", the seed of granular): a
/// study's series (the paper's scenes) as typed inputs, the paper's figures redrawn from them
/// (PaperFigures.cpp) and every number and claim the paper states, each set beside ours with
/// a verdict computed from the data (PaperClaims.cpp, the one table of the paper's numbers).
///
/// The series a figure or a claim reads are found by name (kSeries*): a study that names its
/// series so (client/examples/silbert2002.json) gets every figure.

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// The series names the figures and claims read: mu = 0, 0.1, 0.5 on the rough 20 x 20 base
/// (Figs. 4-9, 11, 12), the sizes at mu = 0.5 on the same base (Figs. 1b, 3), the Hertz packing
/// on 20 x 20 (Fig. 1a), the flat 40 x 40 base of N = 128 000 (Figs. 1a, 2, 13) and the
/// cylinder of D = 20 d (Fig. 1b).
inline constexpr const char* kSeriesFriction = "friction";
inline constexpr const char* kSeriesSize = "size";
inline constexpr const char* kSeriesHertz = "hertz";
inline constexpr const char* kSeriesFlat = "flat";
inline constexpr const char* kSeriesCylinder = "cylinder";

/// One parameter point of a series: its swept numbers (seed left out), the statistics of its
/// succeeded seeds and how many of its jobs are in which state.
struct SeriesPoint {
  std::map<std::string, double> values;     ///< swept numeric fields, e.g. {"mu": 0.5}
  std::string label;                        ///< "mu = 0.5", "n = 20000" or the series name
  std::string scene;                        ///< the scene in words: "hertz rough 20x20, N = 20000"
  std::vector<schema::Statistics> samples;  ///< one per succeeded seed
  std::size_t jobs = 0;                     ///< jobs of the point
  std::size_t failed = 0;                   ///< failed or cancelled
  std::size_t pending = 0;                  ///< queued or running
  std::vector<std::string> jobIds;          ///< the point's jobs, in study order
};

/// The normal forces of the particle-particle contacts of one packing by height (Fig. 13's
/// claim on the absolute forces): contact point heights [d], |F_n| [m g], the packing's base
/// and free surface [d].
struct ForceDepthSample {
  std::vector<double> z;
  std::vector<double> fn;
  double zBase = 0.0;
  double zTop = 0.0;
};

/// What the figures and claims read from a study.
struct ReproductionData {
  std::string studyId;
  std::string studyName;
  /// Points of each series by its name, ascending in the series' first swept number.
  std::map<std::string, std::vector<SeriesPoint>> series;
  /// Fig. 13: the stored force-network pictures (absolute F_n > 2 F̄, depth-normalised f_n > 2)
  /// of the largest flat-base job; empty until it succeeded.
  std::string networkJob;
  std::string networkAbsoluteSvg;
  std::string networkNormalisedSvg;
  /// Fig. 13's claim: the contact forces of each succeeded job of the largest flat-base point.
  std::vector<ForceDepthSample> flatForces;
};

/// A number of ours: the mean over seeds and its standard error, or why there is none.
struct Measurement {
  double mean = schema::kNotANumber;
  double standardError = schema::kNotANumber;  ///< sqrt(sum (x - mean)^2 / (n - 1)) / sqrt(n)
  std::size_t seeds = 0;
  std::string reason;  ///< non-empty: not computed (series not run, job failed, too few seeds,
                       ///< statistic null)
  bool computed() const { return reason.empty(); }
};

/// How a claim compares ours with the paper's number.
enum class ClaimKind {
  Value,    ///< ours = value (within max(2 SE, tolerance))
  Greater,  ///< ours > value (agrees unless ours <= value - 2 SE)
  Less,     ///< ours < value (agrees unless ours >= value + 2 SE)
  Range,    ///< value <= ours <= upper (widened by max(2 SE, tolerance))
};

/// "value", "greater", "less", "range".
const char* claimKindName(ClaimKind kind);

/// The outcome of a claim.
enum class Verdict { Agrees, Differs, NotComputed };

/// "agrees", "differs", "not_computed".
const char* verdictName(Verdict verdict);

/// A verdict and, when computed, how far ours lies from the paper's value (or the nearest edge
/// of what the claim allows) in standard errors, signed (ours - paper); 0 inside a range or on
/// the allowed side of a bound. NaN when the standard error is 0.
struct Judgement {
  Verdict verdict = Verdict::NotComputed;
  double deviationSe = schema::kNotANumber;
  double margin = schema::kNotANumber;  ///< the allowance used: max(2 SE, tolerance)
};

/// Judges ours against a claim: a measurement that is not computed (or not finite, or lacks a
/// finite standard error) is NotComputed; otherwise the rule of the kind (ClaimKind) with the
/// margin max(2 SE, tolerance) (tolerance: the claim's stated one, or half a unit of the last
/// digit the paper gives; 0 for bounds).
Judgement judgeClaim(ClaimKind kind, double value, double upper, double tolerance,
                     const Measurement& ours);

/// One entry of the table of the paper's numbers and claims (PaperClaims.cpp).
struct PaperClaim {
  const char* id;      ///< stable key, e.g. "fig2.full.beta"
  int figure;          ///< 1-13 (0: the packings of Sec. II)
  const char* source;  ///< where the paper states it (section, paragraph, caption)
  const char* words;   ///< the paper's words
  ClaimKind kind;
  double value;      ///< the paper's number (or the bound, or the range's lower end)
  double upper;      ///< the range's upper end (Range only)
  double tolerance;  ///< stated, or half a unit of the paper's last digit
  const char* toleranceNote;
  const char* measure;  ///< what ours is, in words
  Measurement (*ours)(const ReproductionData& data);
};

/// The table: every number and claim the paper states about a figure (and the packings).
const std::vector<PaperClaim>& paperClaims();

/// A claim evaluated on a study.
struct ClaimResult {
  const PaperClaim* claim = nullptr;
  Measurement ours;
  Judgement judgement;
  std::string sentence;  ///< ours against the paper in words, with the verdict
};

/// Evaluates every claim of paperClaims() on the data, in table order.
std::vector<ClaimResult> evaluateClaims(const ReproductionData& data);

/// One figure of the paper as a study plot.
struct PaperFigure {
  const char* name;  ///< "fig1" ... "fig13" (no fig10: a schematic)
  int number;
  const char* title;                ///< the paper's caption, shortened
  std::vector<const char*> series;  ///< the series it needs
};

/// The paper's figures that have a plot, in order.
const std::vector<PaperFigure>& paperFigures();

/// The figure of that name, or null.
const PaperFigure* paperFigure(const std::string& name);

/// True when every series the figure needs is in the study (data.series has it).
bool hasSeriesFor(const PaperFigure& figure, const std::vector<std::string>& seriesNames);

/// Draws the figure from the data (SVG text, in memory): the seed means with standard-error
/// bars, the paper's axes, one curve per mu, N, law or scene. Curves of points without samples
/// are left out and named under the plot. Throws std::invalid_argument for an unknown name.
std::string drawPaperFigure(const std::string& name, const ReproductionData& data);

/// An SVG document made ready to inline into another document (an HTML page, another SVG):
/// no XML declaration, the root's width and height in user units (PLplot writes points), and
/// every id, with the url(#...) and href="#..." that refer to it, prefixed by idPrefix + "-" so
/// that several pictures in one document do not share ids.
std::string embeddableSvg(const std::string& svg, const std::string& idPrefix);

}  // namespace granular::analysis
