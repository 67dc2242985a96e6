#pragma once
/// Contact laws as small stateless types plugged into the one pair loop (CONVENTIONS "Seams").
/// Paper Eqs. (1)-(2): F_n = f(delta/d)(k_n delta n - m_eff gamma_n v_n),
///                     F_t = f(delta/d)(-k_t ds_t - m_eff gamma_t v_t).

#include <cmath>

namespace granular::engine {

/// Hooke (linear spring): f(x) = 1.
struct HookeLaw {
  static constexpr const char* kName = "hooke";
  /// The prefactor f(delta/d) with d = the sum of the radii (the diameter for equal spheres).
  static double factor(double /*overlap*/, double /*contactDiameter*/) { return 1.0; }
  /// Elastic energy stored by a normal overlap: k_n delta^2 / 2.
  static double normalEnergy(double kn, double overlap, double /*contactDiameter*/) {
    return 0.5 * kn * overlap * overlap;
  }
};

/// Hertz: f(x) = sqrt(x), so |F_n| = k_n delta^{3/2} / sqrt(d) without damping.
struct HertzLaw {
  static constexpr const char* kName = "hertz";
  static double factor(double overlap, double contactDiameter) {
    return std::sqrt(overlap / contactDiameter);
  }
  /// Elastic energy: integral of k_n x^{3/2}/sqrt(d) dx = (2/5) k_n delta^{5/2} / sqrt(d).
  static double normalEnergy(double kn, double overlap, double contactDiameter) {
    return 0.4 * kn * overlap * overlap * std::sqrt(overlap / contactDiameter);
  }
};

}  // namespace granular::engine
