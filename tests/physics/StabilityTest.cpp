// The stability map against velocity Verlet's analytic limit, and both sides of every guard:
// the validation's refusal, the overlap bound and the kinetic-energy bound.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "PhysicsHelpers.hpp"
#include "granular/engine/Probe.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::test {
namespace {

using engine::binaryCollision;
using engine::sustainedContact;

/// dt = fraction * 2/omega of the Hooke pair (omega^2 = 2 k_n / m), gamma_n = gammaDt / dt.
SceneSpec hookeAt(double fraction, double gammaDt) {
  SceneSpec s = freeSpace();
  s.dt = fraction * 2.0 / std::sqrt(2.0 * s.kn);
  s.gammaN = gammaDt / s.dt;
  return s;
}

TEST(StabilityMap, HookeBoundariesAreWithinTenPercentOfTheAnalyticLimit) {
  const schema::StabilityMap map = engine::stabilityMap();
  ASSERT_EQ(map.laws.size(), 2u);
  for (const schema::StabilityLaw& law : map.laws) {
    const bool hooke = law.law == schema::ContactLaw::Hooke;
    std::printf("%s: dt unit 2/omega = %.4e tau (overlap %.3g d, impact speed %.3g d/tau)\n",
                hooke ? "hooke" : "hertz", law.dtUnit, law.referenceOverlap, law.impactSpeed);
    std::printf(
        "  gamma_n dt | e err 1%%  e err 10%% | energy grows  blow-up  refused | analytic\n");
    for (const schema::StabilityBoundaries& b : law.boundaries) {
      std::printf("  %9.3f | %8.4f %9.4f | %12.4f %8.4f %8.4f | %8.4f\n", b.gammaDt, b.restitution1,
                  b.restitution10, b.energyGrows, b.blowUp, b.refused, b.analytic);
      ASSERT_TRUE(std::isfinite(b.energyGrows) && std::isfinite(b.blowUp) &&
                  std::isfinite(b.refused));
      // the run never blows up before its energy grows; accuracy goes long before stability
      EXPECT_LE(b.energyGrows, b.blowUp * (1 + 1e-3));
      if (b.gammaDt == 0.0) {
        EXPECT_LT(b.restitution1, b.restitution10);
        EXPECT_LT(b.restitution10, b.energyGrows);
      }
      if (!hooke) {
        // the engine takes Hertz's stiffness at the overlap bound: it refuses before the limit
        EXPECT_LT(b.refused, b.energyGrows);
        continue;
      }
      EXPECT_NEAR(b.energyGrows / b.analytic, 1.0, 0.10) << "gamma_n dt " << b.gammaDt;
      EXPECT_NEAR(b.blowUp / b.analytic, 1.0, 0.10) << "gamma_n dt " << b.gammaDt;
      // the refusal is the engine's criticalTimeStep, exact for this integrator
      EXPECT_NEAR(b.refused / b.analytic, 1.0, 1e-3) << "gamma_n dt " << b.gammaDt;
    }
  }
}

TEST(StabilityGuards, ValidationRefusesJustAboveTheCriticalStepAndRunsJustBelow) {
  SceneSpec hooke = freeSpace();
  SceneSpec hertz = freeSpace(schema::ContactLaw::Hertz);
  SceneSpec damped = freeSpace();
  damped.gammaN = 2000.0;
  SceneSpec frictional = freeSpace(schema::ContactLaw::Hooke, 0.5);
  frictional.kt = hooke.kn;  // a tangential mode stiffer than the normal one
  for (SceneSpec spec : {hooke, hertz, damped, frictional}) {
    const double dtc = engine::criticalTimeStep(spec);
    spec.dt = 0.99 * dtc;
    EXPECT_NO_THROW(engine::validateScene(spec));
    if (spec.mu == 0.0) {  // the collision probe is frictionless: its own limit is this one
      const engine::CollisionProbe inside = binaryCollision(spec, 1.0);
      EXPECT_FALSE(inside.refused) << inside.diagnostic;
      EXPECT_TRUE(inside.separated) << inside.diagnostic;
    }
    spec.dt = 1.01 * dtc;
    try {
      engine::validateScene(spec);
      ADD_FAILURE() << "dt = 1.01 dt_c accepted (mu " << spec.mu << ", gamma_n " << spec.gammaN
                    << ")";
    } catch (const schema::ConfigError& e) {
      EXPECT_EQ(e.field(), "dt");
      EXPECT_NE(std::string(e.what()).find("critical time step"), std::string::npos) << e.what();
    }
    if (spec.mu == 0.0) {
      EXPECT_TRUE(binaryCollision(spec, 1.0).refused);
    }
  }
}

TEST(StabilityGuards, UnstableSustainedContactIsStoppedByTheOverlapGuard) {
  for (double gammaDt : {0.0, 0.05}) {
    const double limit = std::sqrt(1.0 - 0.5 * gammaDt);
    SceneSpec inside = hookeAt(0.98 * limit, gammaDt);
    inside.gammaN *= 0.5;  // two contacts of m_eff = m
    const engine::ContactProbe ok = sustainedContact(inside, 0.025, 2000);
    EXPECT_FALSE(ok.stopped) << ok.diagnostic;
    EXPECT_LE(ok.energyGrowth, 1.01);
    SceneSpec outside = hookeAt(1.02 * limit, gammaDt);
    outside.gammaN *= 0.5;
    outside.allowUnstableTimeStep = true;
    const engine::ContactProbe blown = sustainedContact(outside, 0.025, 2000);
    EXPECT_TRUE(blown.stopped) << "gamma_n dt " << gammaDt;
    EXPECT_NE(blown.diagnostic.find("overlap"), std::string::npos) << blown.diagnostic;
  }
}

TEST(StabilityGuards, OverlapBoundStopsAHeadOnCollisionJustPastIt) {
  // undamped Hooke: the peak overlap is v / omega, omega = sqrt(2 k_n / m)
  SceneSpec spec = freeSpace();
  spec.gammaN = 0.0;
  spec.dt = 1e-5;
  const double omega = std::sqrt(2.0 * spec.kn);
  const engine::CollisionProbe below = binaryCollision(spec, 0.97 * spec.overlapBound * omega);
  EXPECT_TRUE(below.separated) << below.diagnostic;
  EXPECT_FALSE(below.stopped);
  EXPECT_NEAR(below.maxOverlap / (0.97 * spec.overlapBound), 1.0, 1e-3);
  const engine::CollisionProbe above = binaryCollision(spec, 1.03 * spec.overlapBound * omega);
  EXPECT_TRUE(above.stopped);
  EXPECT_NE(above.diagnostic.find("exceeds the bound"), std::string::npos) << above.diagnostic;
}

TEST(StabilityGuards, KineticEnergyBoundStopsACollisionThatCreatesEnergy) {
  // past the limit a collision gives back more energy than it got; with the overlap guard
  // out of the way the kinetic-energy bound (twice the initial total) must stop it
  SceneSpec inside = hookeAt(0.95, 0.0);
  inside.overlapBound = 0.5;
  const engine::CollisionProbe ok = binaryCollision(inside, 1.0);
  EXPECT_TRUE(ok.separated) << ok.diagnostic;
  EXPECT_LT(ok.restitution * ok.restitution, 2.0);
  SceneSpec outside = hookeAt(1.3, 0.0);
  outside.overlapBound = 0.5;
  outside.allowUnstableTimeStep = true;
  const engine::CollisionProbe blown = binaryCollision(outside, 1.0);
  EXPECT_TRUE(blown.stopped);
  EXPECT_NE(blown.diagnostic.find("kinetic energy"), std::string::npos) << blown.diagnostic;
}

}  // namespace
}  // namespace granular::test
