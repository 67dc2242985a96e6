// Two-body collisions against their analytic answers (the force at a known overlap, the
// restitution and the collision time).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "PhysicsHelpers.hpp"

namespace granular::test {
namespace {

TEST(Collision, HookeRestitutionAndDurationMatchTheDampedOscillator) {
  const SceneSpec spec = freeSpace();
  // m_eff = m/2: delta'' + gamma_n delta' + (2 k_n / m) delta = 0
  const double omega = std::sqrt(2.0 * spec.kn - spec.gammaN * spec.gammaN / 4.0);
  const double tCol = std::numbers::pi / omega;
  const double restitution = std::exp(-spec.gammaN * tCol / 2.0);
  for (double speed : {0.1, 1.0, 5.0}) {
    const Collision c = headOn(spec, speed);
    RecordProperty("duration_v" + std::to_string(speed), std::to_string(c.duration));
    std::printf(
        "hooke v=%.2f: t_col %.6e (analytic %.6e, %+.3f%%), e %.6f (analytic %.6f, %+.3f%%)\n",
        speed, c.duration, tCol, 100 * (c.duration / tCol - 1), c.restitution, restitution,
        100 * (c.restitution / restitution - 1));
    EXPECT_NEAR(c.duration / tCol, 1.0, 0.01) << "speed " << speed;
    EXPECT_NEAR(c.restitution / restitution, 1.0, 0.005) << "speed " << speed;
  }
  EXPECT_NEAR(tCol, 4.97e-3, 0.01e-3);
  EXPECT_NEAR(restitution, 0.88, 0.005);
}

TEST(Collision, HertzDurationScalesAsSpeedToMinusOneFifth) {
  // elastic Hertz (gamma_n = 0): t_col = 2.94 (m_eff^2 d / (k_n^2 v))^{1/5} exactly; fit the
  // exponent over two decades of impact speed
  SceneSpec spec = freeSpace(schema::ContactLaw::Hertz);
  spec.gammaN = 0.0;
  spec.gammaT = 0.0;
  spec.dt = 2e-5;  // just above the floor, 1/1000 of the collision at 1 d/tau: 1.85e-5
  std::vector<double> logV, logT;
  for (double speed = 0.1; speed <= 10.0 * 1.0001; speed *= std::pow(10.0, 0.25)) {
    const Collision c = headOn(spec, speed);
    logV.push_back(std::log(speed));
    logT.push_back(std::log(c.duration));
    EXPECT_NEAR(c.restitution, 1.0, 1e-3);
  }
  const double n = static_cast<double>(logV.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < logV.size(); ++k) {
    sx += logV[k];
    sy += logT[k];
    sxx += logV[k] * logV[k];
    sxy += logV[k] * logT[k];
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  std::printf("hertz: fitted exponent %.5f (expected -0.2)\n", slope);
  EXPECT_NEAR(slope, -0.2, 0.01);
  // the prefactor of Hertz theory: t = 3.2145 (m_eff / k_n)^{2/5} v^{-1/5} for F = k_n delta^{3/2}
  const double prefactor = 3.2145 * std::pow(0.5 / spec.kn, 0.4);
  const double tAtOne = std::exp((sy - slope * sx) / n);
  EXPECT_NEAR(tAtOne / prefactor, 1.0, 0.01);
}

TEST(Collision, DampedHertzDurationExponentIsReported) {
  // with the paper's damping f(delta) m_eff gamma_n v_n the law is only approximately v^{-1/5}
  SceneSpec spec = freeSpace(schema::ContactLaw::Hertz);
  spec.dt = 2e-5;  // just above the floor, 1.85e-5
  const Collision slow = headOn(spec, 0.1), fast = headOn(spec, 10.0);
  const double slope = std::log(fast.duration / slow.duration) / std::log(100.0);
  std::printf("damped hertz: exponent %.4f, e(0.1) = %.4f, e(10) = %.4f\n", slope, slow.restitution,
              fast.restitution);
  EXPECT_NEAR(slope, -0.2, 0.03);
  EXPECT_LT(slow.restitution, 1.0);
}

}  // namespace
}  // namespace granular::test
