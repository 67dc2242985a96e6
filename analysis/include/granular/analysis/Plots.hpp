#pragma once
/// Pictures of the statistics, drawn with PLplot's C++ binding on its svg device into memory
/// (the functions return the SVG text; the render* functions taking a path or a directory also
/// write it, atomically). PLplot keeps global state, so every picture is drawn under one
/// process-wide mutex, one at a time.

#include <string>
#include <vector>

#include "granular/analysis/AnalysisConfig.hpp"
#include "granular/schema/Packing.hpp"
#include "granular/schema/SpeedAccuracy.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::analysis {

/// One picture: its name (the file stem, e.g. "pfn") and its SVG text.
struct Picture {
  std::string name;
  std::string svg;
};

/// Draws a picture for every statistic present in stats: pfn, pfn_partial (P(f_n) with the
/// fit, log y), pft, force_correlation, contact_rdf, contact_angles, networks, phi_profile;
/// and, from the packing, force_network (slice of config.sliceThickness through the middle along
/// y, bonds with depth-normalised f_n > config.networkPictureCut, seed Fig. 13 right) and
/// force_network_absolute (F_n > cut F̄, Fig. 13 left), segments between the centres projected
/// on the x-z plane, coloured continuously red (threshold) to blue (largest), the cell frame.
/// Throws std::invalid_argument on a bad config.
std::vector<Picture> drawPlots(const schema::Packing& packing, const schema::Statistics& stats,
                               const AnalysisConfig& config = {});

/// Writes DIR/NAME.svg for every picture of drawPlots(). Creates dir if needed. Returns the paths
/// written. Throws std::runtime_error when a file cannot be written.
std::vector<std::string> renderPlots(const schema::Packing& packing,
                                     const schema::Statistics& stats, const std::string& dir,
                                     const AnalysisConfig& config = {});

/// The study picture pfn_small_force: the mean P(f_n) (with standard-error bars) at small
/// forces, f < fMax, one curve per value of the swept parameter (seed Fig. 4).
std::string drawSmallForcePlot(const schema::ParameterSweep& sweep, double fMax = 1.5);

/// Writes DIR/pfn_small_force.svg (drawSmallForcePlot). Returns the paths.
std::vector<std::string> renderStudyPlots(const schema::ParameterSweep& sweep,
                                          const std::string& dir, double fMax = 1.5);

/// The speed-accuracy chart (SVG text). x: wall time [s] (log), y: error
/// against the reference (log; exact zeros drawn at 1e-6), one colour per quantity, circles
/// joined for the dt series and triangles for the k_n series, squares round the points on a
/// quantity's Pareto front, the reference's wall time as a dashed line; runs without a result
/// are listed under the chart with their state.
std::string renderSpeedAccuracyChart(const std::vector<schema::SpeedAccuracyRun>& runs,
                                     const std::string& title);

/// Writes PATH: renderSpeedAccuracyChart(runs, title).
void renderSpeedAccuracyChart(const std::vector<schema::SpeedAccuracyRun>& runs,
                              const std::string& path, const std::string& title);

/// The stability map (SVG text), one panel per law. x: dt / (2/omega), y: gamma_n dt;
/// each probe coloured by what happened (restitution error < 1 %, < 10 %, more; energy grows;
/// a guard stopped it; refused), the measured boundaries as lines, the engine's refusal
/// threshold and the analytic limit sqrt(1 - gamma dt/2) beside them.
std::string renderStabilityMap(const schema::StabilityMap& map);

/// Writes PATH: renderStabilityMap(map).
void renderStabilityMap(const schema::StabilityMap& map, const std::string& path);

}  // namespace granular::analysis
