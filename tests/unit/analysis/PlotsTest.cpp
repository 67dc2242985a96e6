// Acceptance 7: every picture renders to a valid SVG with its axes labelled.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>
#include <sstream>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Aggregate.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Plots.hpp"

namespace granular::analysis {
namespace {

namespace fs = std::filesystem;

/// The text a PLplot SVG shows: character references (&#xNN;) decoded, tags removed.
std::string visibleText(const std::string& svg) {
  std::string out;
  bool inTag = false;
  for (std::size_t k = 0; k < svg.size(); ++k) {
    const char c = svg[k];
    if (c == '<') {
      inTag = true;
    } else if (c == '>') {
      inTag = false;
    } else if (!inTag && c == '&' && svg.compare(k, 3, "&#x") == 0) {
      const std::size_t end = svg.find(';', k);
      const unsigned long code = std::stoul(svg.substr(k + 3, end - k - 3), nullptr, 16);
      out += code < 128 ? static_cast<char>(code) : '?';
      k = end;
    } else if (!inTag && c != '\n') {
      out += c;
    }
  }
  return out;
}

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Checks that a file is an SVG showing every label.
void expectSvgWithLabels(const fs::path& path, const std::vector<std::string>& labels) {
  ASSERT_TRUE(fs::exists(path)) << path;
  const std::string svg = readFile(path);
  ASSERT_TRUE(svg.rfind("<?xml", 0) == 0 || svg.rfind("<svg", 0) == 0) << path;
  EXPECT_NE(svg.find("</svg>"), std::string::npos) << path << " is not finished";
  const std::string text = visibleText(svg);
  for (const std::string& label : labels)
    EXPECT_NE(text.find(label), std::string::npos)
        << path.filename() << " lacks \"" << label << "\"";
  // ticks are labelled with numbers
  EXPECT_TRUE(std::regex_search(text, std::regex("[0-9]"))) << path;
}

/// A 12 x 12 x 20 lattice pile, depth-linear forces with random factors, every neighbour bond.
schema::Packing pile() {
  schema::Packing p = testing::cubicLattice(12, 12, 20);
  std::mt19937_64 rng(77);
  std::exponential_distribution<double> exponential(1.0);
  const int n = 12;
  for (int k = 0; k < 20; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::size_t a = std::size_t((k * n + j) * n + i);
        const double depth = 20.0 - k;
        if (k + 1 < 20)
          testing::addPairContact(p, a + n * n, a, depth * exponential(rng),
                                  0.4 * depth * exponential(rng));
        testing::addPairContact(p, std::size_t((k * n + j) * n + (i + 1) % n), a,
                                depth * exponential(rng), 0.4 * depth * exponential(rng));
        testing::addPairContact(p, std::size_t((k * n + (j + 1) % n) * n + i), a,
                                depth * exponential(rng), 0.4 * depth * exponential(rng));
        if (k == 0) testing::addBaseContact(p, a, depth * exponential(rng));
      }
    }
  }
  return p;
}

TEST(Plots, EveryPictureIsALabelledSvg) {
  const fs::path dir = fs::temp_directory_path() / "granular_analysis_plots_test";
  fs::remove_all(dir);
  const schema::Packing p = pile();
  const schema::Statistics stats = analyse(p);
  const std::vector<std::string> written = renderPlots(p, stats, dir.string());
  const std::set<std::string> names = [&] {
    std::set<std::string> out;
    for (const std::string& w : written) out.insert(fs::path(w).stem().string());
    return out;
  }();
  for (const char* name :
       {"pfn", "pfn_partial", "pft", "pfn_base", "force_correlation", "contact_rdf",
        "contact_angles", "networks", "phi_profile", "force_network", "force_network_absolute"})
    EXPECT_TRUE(names.count(name)) << name;
  expectSvgWithLabels(dir / "pfn.svg", {"probability density P(f)", "normal force f",
                                        "depth-normalised", "fit a(1-b e", "data ("});
  expectSvgWithLabels(dir / "pfn_partial.svg", {"probability density P(f)", "partial set"});
  expectSvgWithLabels(dir / "pft.svg", {"probability density P(f)", "tangential force f"});
  expectSvgWithLabels(dir / "pfn_base.svg", {"normal force on the base f"});
  expectSvgWithLabels(dir / "force_correlation.svg",
                      {"distance between contact points r [d]", "force-force correlation F(r)",
                       "normal forces f", "tangential forces f"});
  expectSvgWithLabels(dir / "contact_rdf.svg", {"distance between contact points r [d]",
                                                "radial distribution function g(r)"});
  expectSvgWithLabels(dir / "contact_angles.svg", {"angle of the line of centres with the vertical",
                                                   "[deg]", "all contacts ("});
  expectSvgWithLabels(dir / "networks.svg",
                      {"force threshold f", "fraction", "coordination of the sub-network z",
                       "cluster size [particles]", "force share f"});
  expectSvgWithLabels(dir / "phi_profile.svg", {"packing fraction", "height z [d]", "bulk"});
  expectSvgWithLabels(dir / "force_network.svg",
                      {"x [d]", "height z [d]", "force network", "bonds", "(depth-normalised)"});
  expectSvgWithLabels(dir / "force_network_absolute.svg", {"x [d]", "height z [d]", "bonds"});
  // the network is drawn in a continuous red-to-blue scale: many distinct stroke colours
  std::set<std::string> colours;
  const std::string svg = readFile(dir / "force_network.svg");
  const std::regex stroke("stroke=\"(#[0-9A-Fa-f]{6})\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), stroke); it != std::sregex_iterator();
       ++it)
    colours.insert((*it)[1]);
  EXPECT_GT(colours.size(), 10u);
}

TEST(Plots, StudySmallForcePicture) {
  const fs::path dir = fs::temp_directory_path() / "granular_analysis_study_plots_test";
  fs::remove_all(dir);
  const schema::Statistics s = analyse(pile());
  const schema::ParameterSweep sw = sweep("mu", {{0.0, {s, s}}, {0.5, {s}}});
  const std::vector<std::string> written = renderStudyPlots(sw, dir.string());
  ASSERT_EQ(written.size(), 1u);
  expectSvgWithLabels(dir / "pfn_small_force.svg",
                      {"probability density P(f", "normal force f", "mu = 0 (2 seeds)",
                       "mu = 0.5 (1 seeds)", "small-force region"});
}

TEST(Plots, InMemoryChartsAreTheBytesOfTheFiles) {
  // a small speed-accuracy study: the reference, two dt settings (one refused), a softened k_n
  std::vector<schema::SpeedAccuracyRun> runs(4);
  const char* series[] = {"reference", "dt", "dt", "kn"};
  const double wall[] = {40.0, 4.0, schema::kNotANumber, 2.0};
  for (std::size_t k = 0; k < runs.size(); ++k) {
    runs[k].job = "job" + std::to_string(k);
    runs[k].series = series[k];
    runs[k].stepsPerCollision = 50.0 / static_cast<double>(k + 1);
    runs[k].state = std::isfinite(wall[k]) ? "succeeded" : "failed";
    runs[k].wallSeconds = wall[k];
    for (const auto& q : schema::speedAccuracyQuantities()) {
      runs[k].errors[q] =
          k == 0 ? 0.0 : 0.01 * static_cast<double>(k) + 1e-3 * static_cast<double>(q.size());
      runs[k].pareto[q] = k == 1;
    }
  }
  // a map of one law, three probes and one boundary row
  schema::StabilityMap map;
  map.energyThreshold = 1.1;
  map.periods = 40;
  schema::StabilityLaw law;
  law.kn = 2e5;
  law.dtUnit = 2.0 / std::sqrt(4e5);
  for (int k = 0; k < 3; ++k) {
    schema::StabilityPoint p;
    p.dtFraction = 0.3 * (k + 1);
    p.gammaDt = 0.01 * k;
    p.restitution = 0.9 - 0.05 * k;
    p.restitutionReference = 0.9;
    p.restitutionError = 0.05 * k;
    p.energyGrowth = 1.0 + 0.1 * k;
    p.refused = k == 2;
    law.points.push_back(p);
  }
  schema::StabilityBoundaries b;
  b.energyGrows = 0.8;
  b.analytic = 1.0;
  law.boundaries.push_back(b);
  map.laws.push_back(law);

  const fs::path dir = fs::temp_directory_path() / "granular_analysis_memory_plots_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  renderSpeedAccuracyChart(runs, (dir / "chart.svg").string(), "speed against accuracy: t");
  renderStabilityMap(map, (dir / "stability.svg").string());
  const std::string chart = renderSpeedAccuracyChart(runs, "speed against accuracy: t");
  const std::string stability = renderStabilityMap(map);
  ASSERT_GT(chart.size(), 1000u);
  EXPECT_NE(chart.find("</svg>"), std::string::npos);
  EXPECT_EQ(chart, readFile(dir / "chart.svg"));
  EXPECT_EQ(stability, readFile(dir / "stability.svg"));
  // twice in a row: PLplot's state does not leak from one picture into the next
  EXPECT_EQ(renderStabilityMap(map), stability);
  fs::remove_all(dir);
}

TEST(Plots, UnwritableDirectoryThrows) {
  const schema::Packing p = pile();
  EXPECT_THROW(renderPlots(p, schema::Statistics{}, "/proc/granular-no-such-dir"), std::exception);
}

}  // namespace
}  // namespace granular::analysis
