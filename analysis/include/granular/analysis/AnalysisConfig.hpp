#pragma once
/// Configuration of the statistics of a packing. Every parameter has a documented default;
/// validate() throws std::invalid_argument (StatisticConfigError) naming the parameter and its
/// value.

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "granular/analysis/ForceLaw.hpp"

namespace granular::analysis {

/// Which statistics analyse() computes, by their registered names ("pfn", "contact_rdf", ...);
/// only those asked for are computed. The packing scalars (phi_bulk, z, Coulomb fraction,
/// height) are always computed: they are cheap and define the bulk region the others use.
struct StatisticsSelection {
  /// The names chosen; std::nullopt: every registered statistic.
  std::optional<std::set<std::string>> names;

  /// Whether the statistic name is chosen.
  bool wants(const std::string& name) const;

  /// Every statistic (the default).
  static StatisticsSelection all();
  /// Nothing but the packing scalars.
  static StatisticsSelection none();
  /// The statistics named; throws std::invalid_argument on a name that is not registered.
  static StatisticsSelection fromNames(const std::vector<std::string>& names);
};

/// Parameters of analyse(). Lengths in d, forces normalised (f = F / F̄) unless stated.
struct AnalysisConfig {
  /// Width of the horizontal slabs whose mean force normalises f = F / F̄(z) (periodic scenes).
  double slabWidth = 1.0;
  /// Bulk region: contacts and particles at least this far above the base [d]
  /// (the flat base plane, or the top of the rough base).
  double bulkMarginBase = 5.0;
  /// Bulk region: at least this far below the free surface [d].
  double bulkMarginTop = 5.0;
  /// Bulk region of a cylinder: at least this far from the wall [d].
  double bulkMarginWall = 3.0;
  /// Width of the linear force bins of P(f) [f].
  double forceBinWidth = 0.1;
  /// Upper end of the P(f) histogram [f]; samples beyond count in the normalisation.
  double forceMax = 8.0;
  /// How seed Eq. 1 is fitted to each P(f): binned Poisson maximum likelihood over every bin of
  /// the range (the default), or chi-square over the bins holding >= fitMinCount samples.
  FitMethod fitMethod = FitMethod::Poisson;
  /// Fit range: the bins inside [fitMin, fitMax] [f].
  double fitMin = 0.0;
  /// Upper end of the fit range [f].
  double fitMax = 8.0;
  /// Chi-square only: least samples a bin needs to enter the fit (keeps binomial weights
  /// meaningful).
  int fitMinCount = 10;
  /// Least samples inside the fit range for a P(f) to be fitted at all (fewer: no fit, and a
  /// reason).
  int fitMinSamples = 100;
  /// Strong-network threshold on f_n for P(theta) (paper: 2).
  double fcut = 2.0;
  /// Thresholds of the network statistics; default 0, 0.1, ..., 5.
  std::vector<double> fcutGrid = defaultFcutGrid();
  /// Largest separation of F(r) and g(r) [d]; must not exceed half the periodic box.
  double rMax = 5.0;
  /// Bin width of F(r) and g(r) [d].
  double rBinWidth = 0.05;
  /// Bin width of P(theta) [deg]; must divide 90.
  double angleBinWidthDeg = 5.0;
  /// Bin width of the packing-fraction profile [d].
  double profileBinWidth = 0.2;
  /// Free surface: the highest z where phi(z) >= this fraction of the profile's median.
  double surfacePhiFraction = 0.5;
  /// A mobile particle with fewer contacts than this is a rattler. Default 3: under gravity a
  /// sphere is held by 3 contacts (d + 1 = 4 is the criterion of jammed packings without
  /// gravity; iterated, it empties a real mu = 0.5 pour, where 17 % of the bulk particles
  /// rest on exactly 3 contacts and none on fewer).
  int rattlerMinContacts = 3;
  /// Remove rattlers iteratively (a removal lowers the neighbours' counts and may make new
  /// rattlers: the k-core of the contact graph); false: one pass, contacts with the rattlers
  /// found in it are not counted, but no new rattlers are made.
  bool rattlerIterate = true;
  /// A contact is at the Coulomb limit when |F_t| >= coulombTolerance mu |F_n|.
  double coulombTolerance = 0.99;
  /// Thickness of the force-network slice through the middle of the cell along y [d].
  double sliceThickness = 4.0;
  /// Threshold of the force-network pictures: f > networkPictureCut (depth-normalised) and
  /// F > networkPictureCut F̄ (absolute).
  double networkPictureCut = 2.0;
  /// Which statistics to compute.
  StatisticsSelection compute = StatisticsSelection::all();

  /// Throws StatisticConfigError, a std::invalid_argument ("AnalysisConfig: rMax = -1 must be
  /// > 0"), on a bad value: the shared parameters here, then each registered statistic's own.
  void validate() const;

  /// 0, 0.1, ..., 5.
  static std::vector<double> defaultFcutGrid();
};

}  // namespace granular::analysis
