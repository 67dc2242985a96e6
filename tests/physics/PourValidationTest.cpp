// Pours of the paper's protocol against the known packing fractions and coordination numbers.
// CTest label `validation`: each pour is N = 2000 on a 10x10 rough base.
// GRANULAR_VALIDATION_THREADS sets the engine threads (default 1).

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "granular/analysis/Analysis.hpp"
#include "granular/engine/Simulation.hpp"

namespace granular::test {
namespace {

struct PourResult {
  double phi = 0.0, z = 0.0;
  std::int64_t steps = 0;
  engine::RunEnd end = engine::RunEnd::Running;
  double rate = 0.0;
};

PourResult pour(double mu, double maxTime, double keRatio = engine::SettleSpec{}.keRatio) {
  engine::SceneSpec spec;
  spec.scene = schema::SceneKind::PeriodicRough;
  spec.lx = spec.ly = 10.0;
  spec.n = 2000;
  spec.mu = mu;
  spec.seed = 1;
  spec.settle.maxTime = maxTime;
  spec.settle.keRatio = keRatio;
  const char* threads = std::getenv("GRANULAR_VALIDATION_THREADS");
  spec.threads = threads ? std::atoi(threads) : 1;
  engine::Simulation sim = engine::Simulation::pour(spec);
  PourResult r;
  r.end = sim.run();
  const schema::Statistics stats = analysis::analyse(sim.packing());
  r.phi = stats.packing.phiBulk;
  r.z = stats.packing.zMean;
  r.steps = sim.stepCount();
  r.rate = sim.metrics().particleStepsPerSecond;
  std::printf(
      "mu %.1f, ke_ratio %.0e: phi_bulk %.4f, z_mean %.3f, %lld steps (%s), %.3g particle-steps/s "
      "on %d threads\n",
      mu, keRatio, r.phi, r.z, static_cast<long long>(r.steps), engine::runEndName(r.end), r.rate,
      spec.threads);
  return r;
}

TEST(PourValidation, FrictionalPileMatchesTheKnownPackingFractionAndCoordination) {
  // ke_ratio 1e-7, looser than the default: at 1e-8 this pile may take longer than 60 tau, its
  // whole height still breathing at ~1e-4 d/tau (mean KE ~1e-8 m g d) long after its structure
  // is fixed, and the suite has to stay short
  const PourResult r = pour(0.5, 60.0, 1e-7);
  EXPECT_TRUE(engine::isSettled(r.end)) << engine::runEndName(r.end);
  EXPECT_GE(r.phi, 0.58);
  EXPECT_LE(r.phi, 0.61);
  EXPECT_GE(r.z, 4.3);
  EXPECT_LE(r.z, 5.0);
}

TEST(PourValidation, FrictionlessPileIsDenserAndNearlyIsostatic) {
  // frictionless piles creep for a long time; 200 tau (the default time limit) covers the 1-2.5e6
  // steps that the same model needs in LAMMPS
  const PourResult r = pour(0.0, 200.0);
  EXPECT_GE(r.phi, 0.625);
  EXPECT_LE(r.phi, 0.645);
  EXPECT_GE(r.z, 5.8);
  EXPECT_LE(r.z, 6.3);
}

}  // namespace
}  // namespace granular::test
