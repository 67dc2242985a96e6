// Scenes, determinism, checkpoint/restore and stability guards.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>

#include "PhysicsHelpers.hpp"
#include "granular/engine/Errors.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::test {
namespace {

SceneSpec smallRough(double mu, int threads = 1) {
  SceneSpec spec;
  spec.scene = schema::SceneKind::PeriodicRough;
  spec.lx = spec.ly = 6.0;
  spec.n = 300;
  spec.mu = mu;
  spec.threads = threads;
  spec.seed = 42;
  return spec;
}

bool samePacking(const schema::Packing& a, const schema::Packing& b) {
  if (a.particles.size() != b.particles.size() || a.contacts.size() != b.contacts.size())
    return false;
  for (std::size_t k = 0; k < a.particles.size(); ++k) {
    const auto &p = a.particles[k], &q = b.particles[k];
    if (std::memcmp(&p.position, &q.position, sizeof p.position) != 0 ||
        std::memcmp(&p.velocity, &q.velocity, sizeof p.velocity) != 0 ||
        std::memcmp(&p.spin, &q.spin, sizeof p.spin) != 0)
      return false;
  }
  for (std::size_t k = 0; k < a.contacts.size(); ++k) {
    const auto &c = a.contacts[k], &d = b.contacts[k];
    if (c.i != d.i || c.j != d.j ||
        std::memcmp(&c.normalForce, &d.normalForce, sizeof c.normalForce) != 0 ||
        std::memcmp(&c.tangentialForce, &d.tangentialForce, sizeof c.tangentialForce) != 0 ||
        std::memcmp(&c.point, &d.point, sizeof c.point) != 0)
      return false;
  }
  return true;
}

TEST(Scenes, FrozenBaseNeverMovesAndNobodyReachesThePlaneBelowIt) {
  Simulation sim = Simulation::pour(smallRough(0.5));
  ASSERT_GT(sim.frozenCount(), 20u);
  const schema::Packing before = sim.packing();
  sim.step(70000);  // the 14 d column has landed on the base
  const schema::Packing after = sim.packing();
  for (std::size_t k = sim.mobileCount(); k < before.particles.size(); ++k) {
    ASSERT_TRUE(after.particles[k].frozen);
    EXPECT_EQ(std::memcmp(&before.particles[k].position, &after.particles[k].position,
                          sizeof(schema::Vec3)),
              0);
  }
  int pf = 0;
  for (const schema::Contact& c : after.contacts) {
    EXPECT_NE(c.kind, schema::ContactKind::ParticleWall)
        << "a particle fell through the rough base";
    if (c.kind == schema::ContactKind::ParticleFrozen) ++pf;
  }
  EXPECT_GT(pf, 10);
}

TEST(Scenes, CylinderKeepsEveryParticleInside) {
  SceneSpec spec;
  spec.scene = schema::SceneKind::Cylinder;
  spec.cylinderDiameter = 6.0;
  spec.n = 250;
  spec.mu = 0.5;
  Simulation sim = Simulation::pour(spec);
  int wallContacts = 0;
  for (int chunk = 0; chunk < 80; ++chunk) {
    sim.step(1000);
    for (std::size_t i = 0; i < sim.mobileCount(); ++i) {
      const V3 x = sim.position(static_cast<std::int64_t>(i));
      ASSERT_LT(std::hypot(x.x, x.y) + 0.5 - 3.0, spec.overlapBound) << "particle " << i;
      ASSERT_GT(x.z, 0.5 - spec.overlapBound);
    }
  }
  for (const schema::Contact& c : sim.packing().contacts) {
    if (c.wall == schema::WallKind::Cylinder) ++wallContacts;
  }
  EXPECT_GT(wallContacts, 10);
}

TEST(Determinism, SameSpecAndSeedGiveIdenticalPackings) {
  for (int threads : {1, 2}) {
    Simulation a = Simulation::pour(smallRough(0.5, threads));
    Simulation b = Simulation::pour(smallRough(0.5, threads));
    a.step(8000);
    b.step(8000);
    EXPECT_TRUE(samePacking(a.packing(), b.packing())) << threads << " threads";
  }
  // a different seed gives a different packing (the test can fail)
  SceneSpec other = smallRough(0.5);
  other.seed = 43;
  Simulation a = Simulation::pour(smallRough(0.5)), c = Simulation::pour(other);
  a.step(100);
  c.step(100);
  EXPECT_FALSE(samePacking(a.packing(), c.packing()));
}

TEST(Determinism, ThreadCountAndFusedStepsDoNotChangeTheResult) {
  // a pour (falling, colliding, list rebuilds: phased steps between fused ones) on a base wide
  // enough that the sweep has many blocks and defers the particles the periodic wrap uses
  // late: fused on 1, 2 and 3 threads and phased on 2, it ends bitwise where one thread's
  // phased steps end (the shared particles' sums are folded in one-thread order); the rows'
  // split follows the threads' measured speed, which therefore changes nothing either
  for (double mu : {0.0, 0.5}) {
    SceneSpec spec = smallRough(mu, 1);
    spec.lx = spec.ly = 14.0;
    spec.n = 2000;
    SceneSpec phasedSpec = spec;
    phasedSpec.fusedSteps = false;
    Simulation reference = Simulation::pour(phasedSpec);
    reference.step(15000);
    EXPECT_GT(reference.metrics().neighbourBuilds, 5);
    EXPECT_EQ(reference.metrics().fusedSteps, 0);
    for (int threads : {1, 2, 3}) {
      for (bool fused : {true, false}) {
        if (threads != 2 && !fused) continue;  // phased on 1 thread is the reference
        SceneSpec other = spec;
        other.threads = threads;
        other.fusedSteps = fused;
        Simulation sim = Simulation::pour(other);
        sim.step(15000);
        if (fused) {
          EXPECT_GT(sim.metrics().fusedSteps, 10000);  // most steps fused, some not
          EXPECT_LT(sim.metrics().fusedSteps, 15000);
        }
        EXPECT_TRUE(samePacking(reference.packing(), sim.packing()))
            << "mu " << mu << " threads " << threads << (fused ? " fused" : " phased");
      }
    }
  }
}

TEST(Checkpoint, RestoredRunEndsBitwiseIdentical) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("granular-ckpt-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  for (double mu : {0.0, 0.5}) {
    for (int threads : {1, 2}) {
      Simulation uninterrupted = Simulation::pour(smallRough(mu, threads));
      uninterrupted.step(12000);
      Simulation first = Simulation::pour(smallRough(mu, threads));
      first.step(5321);
      const std::string path = (dir / "state.ckpt").string();
      first.checkpoint(path, "spec-A");
      EXPECT_THROW(Simulation::restore(path, "spec-B"), std::runtime_error);
      Simulation resumed = Simulation::restore(path, "spec-A");
      resumed.step(12000 - 5321);
      EXPECT_EQ(resumed.stepCount(), 12000);
      EXPECT_TRUE(samePacking(uninterrupted.packing(), resumed.packing()))
          << "mu " << mu << " threads " << threads;
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Stability, UnstableTimeStepIsRefusedNamingTheLimit) {
  SceneSpec spec = smallRough(0.5);
  const double dtc = engine::criticalTimeStep(spec);
  std::printf("critical dt (hooke, defaults): %.4e\n", dtc);
  EXPECT_NEAR(
      dtc,
      2.0 / std::sqrt(2.0 * spec.kn) *
          (std::sqrt(1 + std::pow(50 / (2 * std::sqrt(4e5)), 2)) - 50 / (2 * std::sqrt(4e5))),
      1e-9);
  spec.dt = 1.01 * dtc;
  try {
    Simulation::pour(spec);
    FAIL() << "an unstable dt was accepted";
  } catch (const schema::ConfigError& e) {
    EXPECT_EQ(e.field(), "dt");
    EXPECT_NE(std::string(e.what()).find("critical time step"), std::string::npos) << e.what();
  }
  spec.dt = 0.99 * dtc;
  EXPECT_NO_THROW(Simulation::pour(spec));
}

TEST(Stability, AbsurdlySmallTimeStepsAreRefusedNamingTheLimit) {
  SceneSpec spec = smallRough(0.5);
  const double collision = std::numbers::pi / std::sqrt(spec.kn / 0.5);  // Hooke, m_eff = 1/2
  for (double dt : {1e-7, 1e-300}) {
    spec.dt = dt;
    try {
      engine::validateScene(spec);
      FAIL() << "dt = " << dt << " was accepted";
    } catch (const schema::ConfigError& e) {
      EXPECT_EQ(e.field(), "dt");
      const std::string what = e.what();
      EXPECT_NE(what.find("of the binary collision time"), std::string::npos) << what;
      EXPECT_NE(what.find("choose dt >= "), std::string::npos) << what;
    }
  }
  spec.dt = 1.001 * collision / 1000.0;
  EXPECT_NO_THROW(engine::validateScene(spec));
  spec.settle.maxTime = 1e6;
  spec.kn = 1e9;  // a stiff law: 1e6 tau at 1/1000 of its collision is over 1e12 steps
  spec.dt = std::numbers::pi / std::sqrt(spec.kn / 0.5) / 999.0;
  try {
    engine::validateScene(spec);
    FAIL() << "a run of " << spec.settle.maxTime / spec.dt << " steps was accepted";
  } catch (const schema::ConfigError& e) {
    EXPECT_EQ(e.field(), "settle.max_time");
  }
}

TEST(Settling, AColumnStillFallingIsNeverSettledByTheKineticCriterion) {
  // the finest step allowed: the particles, released at rest, have barely moved by the end,
  // and their kinetic energy (at most (g t)^2 / 2) stays below ke_ratio the whole run
  SceneSpec spec = smallRough(0.5);
  spec.dt = 1.001 * std::numbers::pi / std::sqrt(spec.kn / 0.5) / 1000.0;
  spec.settle.maxTime = 0.05;
  spec.settle.holdSteps = 200;
  spec.settle.windowSteps = 500;
  spec.settle.keRatio = 1e-2;  // above what the falling column reaches by 0.05 tau
  Simulation sim = Simulation::pour(spec);
  const engine::RunEnd end = sim.run();
  EXPECT_EQ(end, engine::RunEnd::TimeLimit) << engine::runEndName(end);
  EXPECT_NE(end, engine::RunEnd::SettledKinetic);
}

double gravitationalEnergy(const schema::Packing& p) {
  double e = 0.0;
  for (const auto& q : p.particles) {
    if (!q.frozen) e += q.mass * p.gravity * (q.position[2] - p.cell.baseZ);
  }
  return e;
}

TEST(Settling, TheEnergyCriterionEndsAPileThatTheOtherCriteriaLetRockOn) {
  // the kinetic and structural criteria made unreachable: only the energy criterion can end
  // the pour, and it must do so at a state whose kinetic energy is below pe_ratio of its
  // potential energy, well before the time limit
  SceneSpec spec = smallRough(0.5);
  spec.settle.keRatio = 1e-300;
  spec.settle.maxDisplacement = 1e-300;
  spec.settle.maxTime = 60.0;
  Simulation sim = Simulation::pour(spec);
  const engine::RunEnd end = sim.run();
  ASSERT_EQ(end, engine::RunEnd::SettledEnergy) << engine::runEndName(end);
  EXPECT_STREQ(engine::runEndName(end), "energy");
  EXPECT_TRUE(engine::isSettled(end));
  EXPECT_LT(sim.time(), 50.0);
  const schema::Packing p = sim.packing();
  EXPECT_LT(sim.kineticEnergy(), spec.settle.peRatio * gravitationalEnergy(p));
  EXPECT_GT(p.contacts.size(), 3 * p.mobileCount() / 2);  // a pile, not a cloud
}

TEST(Settling, AColumnStillFallingIsNeverSettledByTheEnergyCriterion) {
  // a ratio that a falling column satisfies from its first step (released at rest, its
  // kinetic energy is a small fraction of its height's energy): the pile has not landed, so
  // the criterion must not fire
  SceneSpec spec = smallRough(0.5);
  spec.settle.maxTime = 0.5;
  spec.settle.peRatio = 0.9;
  spec.settle.peHoldSteps = 100;
  spec.settle.windowSteps = 500;
  Simulation sim = Simulation::pour(spec);
  const engine::RunEnd end = sim.run();
  EXPECT_EQ(end, engine::RunEnd::TimeLimit) << engine::runEndName(end);
}

TEST(Scenes, StepAdvancesAfterARunHasEnded) {
  SceneSpec spec = smallRough(0.5);
  spec.settle.maxTime = 0.05;  // run() ends on the time limit after 500 steps
  Simulation sim = Simulation::pour(spec);
  ASSERT_EQ(sim.run(), engine::RunEnd::TimeLimit);
  const std::int64_t ended = sim.stepCount();
  const schema::Packing before = sim.packing();
  sim.step(300);
  EXPECT_EQ(sim.stepCount(), ended + 300);
  EXPECT_FALSE(samePacking(before, sim.packing())) << "the column is still falling";
}

TEST(Stability, BlowUpStopsTheRunWithADiagnostic) {
  // far too soft springs for a head-on impact at 50 d/tau: the overlap bound is crossed
  SceneSpec spec = freeSpace();
  ParticleState a, b;
  a.position = {9.0, 10.0, 10.0};
  b.position = {10.01, 10.0, 10.0};
  a.velocity = {25.0, 0.0, 0.0};
  b.velocity = {-25.0, 0.0, 0.0};
  Simulation sim(spec, {a, b});
  try {
    sim.step(1000);
    FAIL() << "no diagnostic";
  } catch (const engine::SimulationError& e) {
    EXPECT_NE(std::string(e.what()).find("overlap"), std::string::npos) << e.what();
    EXPECT_GE(e.step(), 1);
  }
  // a NaN velocity is caught at the next check
  Simulation nan(spec, {a});
  nan.setVelocity(0, {std::nan(""), 0.0, 0.0});
  EXPECT_THROW(nan.step(200), engine::SimulationError);
}

}  // namespace
}  // namespace granular::test
