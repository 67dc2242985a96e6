// Friction: sliding to rolling at 5/7 of the launch speed; the Coulomb cap.

#include <gtest/gtest.h>

#include <cmath>

#include "PhysicsHelpers.hpp"

namespace granular::test {
namespace {

TEST(Friction, SlidingSphereEndsRollingAtFiveSevenths) {
  for (double mu : {0.1, 0.5}) {
    SceneSpec spec;
    spec.scene = schema::SceneKind::PeriodicFlat;
    spec.mu = mu;
    ParticleState p;
    // resting on the base at the overlap that balances its weight
    p.position = {5.0, 5.0, 0.5 - 1.0 / spec.kn};
    const double v0 = 1.0;
    p.velocity = {v0, 0.0, 0.0};
    Simulation sim(spec, {p});
    // slip ends after t = 2 v0 / (7 mu g); run well past it, then average over 0.5 tau
    const double tRoll = 2.0 * v0 / (7.0 * mu);
    sim.step(static_cast<std::int64_t>(1.5 * tRoll / spec.dt) + 2000);
    double v = 0.0, rolling = 0.0;
    const int samples = 5000;
    for (int k = 0; k < samples; ++k) {
      sim.step(1);
      v += sim.velocity(0).x / samples;
      rolling += 0.5 * sim.spin(0).y / samples;  // rolling without slip: v = R omega_y
    }
    std::printf("mu %.1f: v/v0 = %.5f (5/7 = %.5f), R w / v = %.5f, max |Ft|/(mu|Fn|) = %.12f\n",
                mu, v / v0, 5.0 / 7.0, rolling / v, sim.maxCoulombRatio());
    EXPECT_NEAR(v / v0 / (5.0 / 7.0), 1.0, 0.01);
    EXPECT_NEAR(rolling / v, 1.0, 0.01);
    EXPECT_LE(sim.maxCoulombRatio(), 1.0 + 1e-12);
    EXPECT_GT(sim.maxCoulombRatio(), 0.999);  // it did slide at the Coulomb limit
  }
}

TEST(Friction, CoulombCapHoldsInEveryContactOfAFrictionalPile) {
  SceneSpec spec;
  spec.scene = schema::SceneKind::PeriodicRough;
  spec.lx = spec.ly = 6.0;
  spec.n = 300;
  spec.mu = 0.3;
  Simulation sim = Simulation::pour(spec);
  sim.step(100000);  // ~10 tau: the column has landed
  EXPECT_LE(sim.maxCoulombRatio(), 1.0 + 1e-12);
  const schema::Packing packing = sim.packing();
  int atLimit = 0;
  for (const schema::Contact& c : packing.contacts) {
    const auto& fn = c.normalForce;
    const auto& ft = c.tangentialForce;
    const double n = std::sqrt(fn[0] * fn[0] + fn[1] * fn[1] + fn[2] * fn[2]);
    const double t = std::sqrt(ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]);
    EXPECT_LE(t, spec.mu * n * (1.0 + 1e-12) + 1e-15);
    if (t >= 0.99 * spec.mu * n) ++atLimit;
  }
  std::printf("%zu contacts, %d at the Coulomb limit\n", packing.contacts.size(), atLimit);
  EXPECT_GT(packing.contacts.size(), 300u);
}

}  // namespace
}  // namespace granular::test
