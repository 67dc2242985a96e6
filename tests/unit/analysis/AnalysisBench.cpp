// analysis_bench: acceptance 6. Analyses a synthetic 128 000-particle, ~400 000-contact periodic
// pile (40 x 40 x 80 jittered cubic lattice, nearest-neighbour bonds plus 2 % of the face
// diagonals, depth-linear forces times random factors) with every statistic, and prints the
// time of each. Usage: analysis_bench [--plots DIR] [--json FILE]; threads from OMP_NUM_THREADS.

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "SyntheticPackings.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/schema/StatisticsJson.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace granular;

namespace {

schema::Packing syntheticPile(int side, int layers, std::uint64_t seed) {
  schema::Packing p = analysis::testing::cubicLattice(side, side, layers);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.04, 0.04), unit(0.0, 1.0);
  std::exponential_distribution<double> factor(1.0);
  for (schema::Particle& q : p.particles) {
    for (double& x : q.position) x += jitter(rng);
  }
  auto index = [side](int i, int j, int k) { return std::size_t((k * side + j) * side + i); };
  auto bond = [&](std::size_t a, std::size_t b) {
    const double depth = layers - p.particles[b].position[2];
    const double fn = depth * factor(rng);
    analysis::testing::addPairContact(p, a, b, fn, 0.5 * fn * unit(rng));
  };
  for (int k = 0; k < layers; ++k) {
    for (int j = 0; j < side; ++j) {
      for (int i = 0; i < side; ++i) {
        const std::size_t a = index(i, j, k);
        bond(index((i + 1) % side, j, k), a);
        bond(index(i, (j + 1) % side, k), a);
        if (k + 1 < layers) bond(index(i, j, k + 1), a);
        if (unit(rng) < 0.12) bond(index((i + 1) % side, (j + 1) % side, k), a);
        if (k == 0) analysis::testing::addBaseContact(p, a, layers * factor(rng));
      }
    }
  }
  return p;
}

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string plotDir, jsonPath;
  for (int k = 1; k + 1 < argc; ++k) {
    if (std::strcmp(argv[k], "--plots") == 0) plotDir = argv[k + 1];
    if (std::strcmp(argv[k], "--json") == 0) jsonPath = argv[k + 1];
  }
  auto start = std::chrono::steady_clock::now();
  const schema::Packing packing = syntheticPile(40, 80, 2002);
  std::printf("synthetic pile: %zu particles, %zu contacts (built in %.2f s)\n",
              packing.particles.size(), packing.contacts.size(), seconds(start));
#ifdef _OPENMP
  std::printf("OpenMP threads: %d\n", omp_get_max_threads());
#endif
  analysis::AnalysisTimings timings;
  start = std::chrono::steady_clock::now();
  const schema::Statistics stats = analysis::analyse(packing, {}, &timings);
  const double wall = seconds(start);
  for (const auto& [name, s] : timings.seconds) std::printf("  %-32s %8.3f s\n", name.c_str(), s);
  std::printf("  %-32s %8.3f s (wall %.3f s)\n", "total analyse", timings.total(), wall);
  std::printf("bulk: %zu contacts, %zu particles; phi_bulk %.4f z %.3f; pfn beta %.3f\n",
              stats.packing.bulkContacts, stats.packing.bulkParticles, stats.packing.phiBulk,
              stats.packing.zMean, stats.pfn && stats.pfn->fit ? stats.pfn->fit->beta : 0.0);
  start = std::chrono::steady_clock::now();
  const std::string text = boost::json::serialize(schema::toJson(stats));
  std::printf("  %-32s %8.3f s (%zu bytes)\n", "json", seconds(start), text.size());
  if (!jsonPath.empty()) std::ofstream(jsonPath) << text << "\n";
  if (!plotDir.empty()) {
    start = std::chrono::steady_clock::now();
    const auto written = analysis::renderPlots(packing, stats, plotDir);
    std::printf("  %-32s %8.3f s (%zu pictures in %s)\n", "plots", seconds(start), written.size(),
                plotDir.c_str());
  }
  return wall < 60.0 ? 0 : 1;
}
