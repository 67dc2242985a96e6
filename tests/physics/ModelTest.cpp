// The model a simulation reports (run.model) against what it did: no
// tangential force or spin without friction, the boundaries of each scene, frozen particles
// only under a rough base.

#include <gtest/gtest.h>

#include <cmath>

#include "PhysicsHelpers.hpp"

namespace granular::test {
namespace {

TEST(Model, ReportsTheKernelAndBoundariesThatRan) {
  using schema::ContactLaw;
  using schema::SceneKind;
  for (SceneKind scene : {SceneKind::PeriodicFlat, SceneKind::PeriodicRough, SceneKind::Cylinder}) {
    for (ContactLaw law : {ContactLaw::Hooke, ContactLaw::Hertz}) {
      for (double mu : {0.0, 0.5}) {
        SceneSpec spec;
        spec.scene = scene;
        spec.lx = spec.ly = 6.0;
        spec.cylinderDiameter = 6.0;
        spec.n = 150;
        spec.law = law;
        spec.mu = mu;
        spec.gammaN = 500.0;  // strongly damped: settles within the test's few tau
        spec.gammaT = law == ContactLaw::Hertz ? spec.gammaN : 0.0;  // JobSpec's defaults
        Simulation sim = Simulation::pour(spec);
        sim.step(60000);
        const engine::ModelDescription m = sim.model();
        const std::string where = std::string(schema::sceneKindName(scene)) + " " +
                                  schema::contactLawName(law) + " mu " + std::to_string(mu);
        EXPECT_EQ(m.law, law) << where;
        EXPECT_EQ(m.friction, mu > 0.0) << where;
        EXPECT_EQ(m.rotation, mu > 0.0) << where;
        EXPECT_EQ(m.tangentialDamping, mu > 0.0 && law == ContactLaw::Hertz) << where;
        EXPECT_EQ(m.periodicX, scene != SceneKind::Cylinder) << where;
        EXPECT_EQ(m.periodicY, scene != SceneKind::Cylinder) << where;
        EXPECT_FALSE(m.periodicZ);
        EXPECT_TRUE(m.baseWall) << where;
        EXPECT_EQ(m.cylinderWall, scene == SceneKind::Cylinder) << where;
        EXPECT_EQ(m.frozen > 0, scene == SceneKind::PeriodicRough) << where;
        EXPECT_EQ(m.frozen, sim.frozenCount());
        EXPECT_EQ(m.mobile, 150u);
        EXPECT_DOUBLE_EQ(m.criticalTimeStep, engine::criticalTimeStep(spec));
        // what ran: the frictionless kernel has no tangential force and no rotation
        const schema::Packing p = sim.packing();
        ASSERT_GT(p.contacts.size(), 30u) << where;
        double tangential = 0.0, spin = 0.0;
        for (const auto& c : p.contacts)
          tangential = std::max(tangential, std::hypot(c.tangentialForce[0], c.tangentialForce[1],
                                                       c.tangentialForce[2]));
        for (const auto& q : p.particles)
          spin = std::max(spin, std::hypot(q.spin[0], q.spin[1], q.spin[2]));
        if (mu == 0.0) {
          EXPECT_EQ(tangential, 0.0) << where;
          EXPECT_EQ(spin, 0.0) << where;
        } else {
          EXPECT_GT(tangential, 0.0) << where;
          EXPECT_GT(spin, 0.0) << where;
        }
      }
    }
  }
}

}  // namespace
}  // namespace granular::test
