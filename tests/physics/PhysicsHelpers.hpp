#pragma once
// Small helpers shared by the physics tests.

#include <cmath>
#include <vector>

#include "granular/engine/Simulation.hpp"

namespace granular::test {

using engine::ParticleState;
using engine::SceneSpec;
using engine::Simulation;
using engine::V3;

/// A scene with no gravity and no base: periodic x, y of length 20, for free collisions.
inline SceneSpec freeSpace(schema::ContactLaw law = schema::ContactLaw::Hooke, double mu = 0.0) {
  SceneSpec s;
  s.scene = schema::SceneKind::PeriodicFlat;
  s.lx = s.ly = 20.0;
  s.baseWall = false;
  s.gravity = 0.0;
  s.law = law;
  s.mu = mu;
  s.gammaT = law == schema::ContactLaw::Hooke ? 0.0 : s.gammaN;
  return s;
}

inline double distance(const V3& a, const V3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

/// Result of a head-on collision of two equal spheres.
struct Collision {
  double duration = 0.0;     ///< time with |r_12| < d, from linear interpolation of crossings
  double restitution = 0.0;  ///< -v_rel(after) / v_rel(before)
};

/// Two spheres approach head-on along x with relative speed `speed`; returns the contact
/// duration and the restitution coefficient.
inline Collision headOn(const SceneSpec& spec, double speed) {
  ParticleState a, b;
  a.position = {9.0, 10.0, 10.0};
  b.position = {10.0 + 1e-3, 10.0, 10.0};  // a gap of 1e-3 d
  a.velocity = {0.5 * speed, 0.0, 0.0};
  b.velocity = {-0.5 * speed, 0.0, 0.0};
  Simulation sim(spec, {a, b});
  Collision c;
  double previousGap = distance(sim.position(0), sim.position(1)) - 1.0;
  double tIn = -1.0, tOut = -1.0;
  const double dt = spec.dt;
  for (int k = 0; k < 10'000'000 && tOut < 0.0; ++k) {
    sim.step(1);
    const double gap = distance(sim.position(0), sim.position(1)) - 1.0;
    const double t = sim.time();
    if (previousGap >= 0.0 && gap < 0.0) tIn = t - dt * gap / (gap - previousGap);
    if (tIn >= 0.0 && previousGap < 0.0 && gap >= 0.0) {
      tOut = t - dt * gap / (gap - previousGap);
    }
    previousGap = gap;
  }
  sim.step(10);
  c.duration = tOut - tIn;
  c.restitution = -(sim.velocity(0).x - sim.velocity(1).x) / speed;
  return c;
}

}  // namespace granular::test
