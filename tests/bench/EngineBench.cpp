// Google Benchmark micro-benchmarks of the engine: neighbour build, the force
// kernel per law and friction, and a whole step. Scenes are fcc crystals compressed by 0.1 %
// in a fully periodic box (deterministic, stable, all 12 neighbours in contact: denser than a
// pour's z ~ 4.7, so figures per particle-step are lower than in a packing).
// Run: build/tests/bench/engine_bench [--benchmark_filter=...]; never part of the test suite.

#include <benchmark/benchmark.h>

#include <cmath>

#include "granular/engine/Random.hpp"
#include "granular/engine/Simulation.hpp"

namespace {

using namespace granular;

engine::Simulation crystal(int cellsPerSide, schema::ContactLaw law, double mu, int threads) {
  engine::SceneSpec spec;
  spec.scene = schema::SceneKind::PeriodicFlat;
  spec.periodicZ = true;
  spec.baseWall = false;
  spec.gravity = 0.0;
  spec.law = law;
  spec.mu = mu;
  spec.gammaT = law == schema::ContactLaw::Hooke ? 0.0 : spec.gammaN;
  spec.threads = threads;
  const double a = 0.999 * std::sqrt(2.0);  // nearest neighbours at 0.999 d
  spec.lx = spec.ly = spec.lz = cellsPerSide * a;
  engine::Random rng(5);
  std::vector<engine::ParticleState> ps;
  const double basis[4][3] = {
      {0.25, 0.25, 0.25}, {0.75, 0.75, 0.25}, {0.75, 0.25, 0.75}, {0.25, 0.75, 0.75}};
  for (int x = 0; x < cellsPerSide; ++x)
    for (int y = 0; y < cellsPerSide; ++y)
      for (int z = 0; z < cellsPerSide; ++z)
        for (const auto& b : basis) {
          engine::ParticleState p;
          p.position = {(x + b[0]) * a + rng.uniform(-1e-4, 1e-4),
                        (y + b[1]) * a + rng.uniform(-1e-4, 1e-4),
                        (z + b[2]) * a + rng.uniform(-1e-4, 1e-4)};
          p.velocity = {rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01),
                        rng.uniform(-0.01, 0.01)};
          ps.push_back(p);
        }
  return engine::Simulation(spec, ps);
}

void setCounters(benchmark::State& state, std::size_t particles) {
  state.counters["particles"] = static_cast<double>(particles);
  state.counters["particle_steps_per_s"] = benchmark::Counter(
      static_cast<double>(particles), benchmark::Counter::kIsIterationInvariantRate);
}

void neighbourBuild(benchmark::State& state) {
  engine::Simulation sim =
      crystal(static_cast<int>(state.range(0)), schema::ContactLaw::Hooke, 0.5, 1);
  for (auto _ : state) sim.rebuildNeighbours();
  setCounters(state, sim.mobileCount());
}
BENCHMARK(neighbourBuild)->Arg(8)->Arg(13)->Arg(20)->Unit(benchmark::kMicrosecond);

template <schema::ContactLaw Law>
void forceKernel(benchmark::State& state) {
  const double mu = static_cast<double>(state.range(1)) / 10.0;
  engine::Simulation sim = crystal(static_cast<int>(state.range(0)), Law, mu, 1);
  for (auto _ : state) sim.evaluateForces();
  setCounters(state, sim.mobileCount());
}
BENCHMARK(forceKernel<schema::ContactLaw::Hooke>)
    ->Args({13, 0})
    ->Args({13, 5})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(forceKernel<schema::ContactLaw::Hertz>)
    ->Args({13, 0})
    ->Args({13, 5})
    ->Unit(benchmark::kMicrosecond);

void wholeStep(benchmark::State& state) {
  engine::Simulation sim = crystal(static_cast<int>(state.range(0)), schema::ContactLaw::Hooke, 0.5,
                                   static_cast<int>(state.range(1)));
  const std::int64_t buildsBefore = sim.metrics().neighbourBuilds;
  for (auto _ : state) sim.step(1);
  setCounters(state, sim.mobileCount());
  state.counters["list_builds"] = static_cast<double>(sim.metrics().neighbourBuilds - buildsBefore);
}
BENCHMARK(wholeStep)
    ->Args({8, 1})
    ->Args({13, 1})
    ->Args({20, 1})
    ->Args({32, 1})
    ->Args({8, 2})
    ->Args({13, 2})
    ->Args({20, 2})
    ->Args({32, 2})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
