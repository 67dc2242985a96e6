// Conservation laws of the undamped, frictionless model.

#include <gtest/gtest.h>

#include <cmath>

#include "PhysicsHelpers.hpp"
#include "granular/engine/Random.hpp"

namespace granular::test {
namespace {

/// Spheres in a fully periodic box, no gravity, gamma = 0, mu = 0, random velocities of zero
/// mean (amplitude `speed`). Lattice "fcc" with nearest-neighbour distance `spacing` < 1: a
/// compressed cluster (stable under isotropic compression) whose 12 contacts per sphere all
/// persist; lattice "cubic" with spacing > 1: a dense gas of colliding spheres.
Simulation denseCluster(bool fcc, int threads, double spacing, double speed, double dt) {
  SceneSpec spec = freeSpace();
  spec.gammaN = 0.0;
  spec.periodicZ = true;
  spec.dt = dt;
  spec.threads = threads;
  engine::Random rng(7);
  std::vector<V3> sites;
  const int side = fcc ? 5 : 8;
  const double cellLength = fcc ? spacing * std::sqrt(2.0) : spacing;
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y)
      for (int z = 0; z < side; ++z) {
        sites.push_back({x + 0.25, y + 0.25, z + 0.25});
        if (fcc) {
          sites.push_back({x + 0.75, y + 0.75, z + 0.25});
          sites.push_back({x + 0.75, y + 0.25, z + 0.75});
          sites.push_back({x + 0.25, y + 0.75, z + 0.75});
        }
      }
  spec.lx = spec.ly = spec.lz = side * cellLength;
  const double jitter = fcc ? 1e-4 : 1e-3;
  std::vector<ParticleState> ps;
  V3 mean;
  for (const V3& site : sites) {
    ParticleState p;
    p.position = {site.x * cellLength + rng.uniform(-jitter, jitter),
                  site.y * cellLength + rng.uniform(-jitter, jitter),
                  site.z * cellLength + rng.uniform(-jitter, jitter)};
    p.velocity = {speed * rng.uniform(-1, 1), speed * rng.uniform(-1, 1),
                  speed * rng.uniform(-1, 1)};
    mean.x += p.velocity.x;
    mean.y += p.velocity.y;
    mean.z += p.velocity.z;
    ps.push_back(p);
  }
  for (ParticleState& p : ps) {
    p.velocity.x -= mean.x / ps.size();
    p.velocity.y -= mean.y / ps.size();
    p.velocity.z -= mean.z / ps.size();
  }
  return Simulation(spec, ps);
}

struct Case {
  const char* name;
  bool fcc;
  double spacing, speed, dt;
};

TEST(Conservation, EnergyDoesNotDriftAndMomentumIsConserved) {
  // a compressed cluster (every contact persists: a harmonic network) at the paper's dt, and
  // a dense gas whose contacts open and close; at a contact's onset velocity Verlet makes an
  // O(dt^3) error, so the gas needs a finer dt for the same bound
  const Case cases[] = {{"compressed fcc cluster", true, 0.995, 0.01, 1e-4},
                        {"colliding gas", false, 1.02, 1.0, 1e-5}};
  for (const Case& cs : cases)
    for (int threads : {1, 2}) {
      Simulation sim = denseCluster(cs.fcc, threads, cs.spacing, cs.speed, cs.dt);
      const V3 p0 = sim.momentum();
      const double e0 = sim.kineticEnergy() + sim.potentialEnergy();
      const int steps = 100'000, window = 2000, sample = 10;
      // drift: mean energy over the first and the last window (averages out the bounded
      // O((omega dt)^2) oscillation of the energy inside each contact)
      double first = 0.0, last = 0.0, maxDeviation = 0.0;
      int nFirst = 0, nLast = 0;
      double momentumScale = 0.0;
      for (int k = 1; k <= steps; k += sample) {
        sim.step(sample);
        const double e = sim.kineticEnergy() + sim.potentialEnergy();
        maxDeviation = std::max(maxDeviation, std::fabs(e - e0) / e0);
        if (k <= window) {
          first += e;
          ++nFirst;
        }
        if (k > steps - window) {
          last += e;
          ++nLast;
        }
      }
      first /= nFirst;
      last /= nLast;
      const double drift = std::fabs(last - first) / e0;
      const V3 p1 = sim.momentum();
      for (std::size_t i = 0; i < sim.mobileCount(); ++i) {
        const V3 v = sim.velocity(static_cast<std::int64_t>(i));
        momentumScale += std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
      }
      const double dp = std::sqrt((p1.x - p0.x) * (p1.x - p0.x) + (p1.y - p0.y) * (p1.y - p0.y) +
                                  (p1.z - p0.z) * (p1.z - p0.z));
      std::printf(
          "%s, dt %.0e, threads %d: energy drift %.3e (largest excursion %.3e), |dP| %.3e of "
          "sum|p| %.3e\n",
          cs.name, cs.dt, threads, drift, maxDeviation, dp, momentumScale);
      EXPECT_LT(drift, 1e-6);
      EXPECT_LT(dp, 1e-12 * momentumScale * 1e3);  // round-off: 1e-9 of the momentum scale
    }
}

}  // namespace
}  // namespace granular::test
