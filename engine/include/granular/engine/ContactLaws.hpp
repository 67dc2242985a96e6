#pragma once
/// Contact laws, and the one contact kernel that applies them.
///
/// A law is a small stateless type: its scale f(delta/d), its normal part (spring + dashpot
/// along n), its tangential part (spring stiffness and dashpot of the tangential history), its
/// elastic energy and its stiffness. The paper's laws (Silbert, Grest & Landry 2002, Eqs. 1-2)
/// share the parts and differ in f:
///     F_n = f(delta/d) (k_n delta n - m_eff gamma_n v_n),
///     F_t = f(delta/d) (-k_t Delta s_t - m_eff gamma_t v_t),  |F_t| <= mu |F_n|.
/// `contactKernel` composes a law in the fixed order normal -> damping -> tangential spring ->
/// Coulomb cap. It works on one contact in plain doubles: the pair loop calls it inside an
/// `omp simd` loop (one call is one SIMD lane, every branch a select), the walls and the
/// contact output call it for a single contact, so the forces are written once.
///
/// The law of a run is a `ContactLawModel` alternative, chosen once from `schema::ContactLaw`
/// by `contactLawModel` and dispatched with `std::visit`; every visit instantiates every law,
/// so a law lacking a member, or an enumerator without a law, does not compile.
/// Units: d = m = g = 1 (lengths in d, forces in m g, time in tau = sqrt(d/g)).

#include <cmath>
#include <numbers>
#include <string>
#include <variant>

#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpec.hpp"

namespace granular::engine {

/// The coefficients of a run's contacts, copied once per force evaluation so that the kernel
/// reads locals: k_n, k_t [m g / d], gamma_n, gamma_t [1/tau], mu, the time step dt [tau].
struct ContactCoefficients {
  double kn, kt, gammaN, gammaT, mu, dt;
};

/// The parts the paper's laws share, scaled by the law's f = Law::scale(delta, d) (CRTP: Law
/// derives from SpringDashpotLaw<Law> and provides scale and normalEnergy).
template <class Law>
struct SpringDashpotLaw {
  /// Normal part, spring and dashpot: F_n . n = f (k_n delta - m_eff gamma_n v_n) [m g];
  /// vn = (v_i - v_j) . n, negative when approaching.
  [[gnu::always_inline]] static double normalForce(const ContactCoefficients& c, double f,
                                                   double overlap, double effectiveMass,
                                                   double vn) {
    return f * (c.kn * overlap - effectiveMass * c.gammaN * vn);
  }
  /// Tangential spring stiffness f k_t [m g / d].
  [[gnu::always_inline]] static double tangentialStiffness(const ContactCoefficients& c, double f) {
    return f * c.kt;
  }
  /// Tangential dashpot f m_eff gamma_t [m / tau].
  [[gnu::always_inline]] static double tangentialDamping(const ContactCoefficients& c, double f,
                                                         double effectiveMass) {
    return f * effectiveMass * c.gammaT;
  }
  /// Dashpot over spring, m_eff gamma_t / k_t [tau] (f cancels): the Coulomb cap sets the
  /// spring so that spring and dashpot together give the capped force.
  [[gnu::always_inline]] static double dampingOverStiffness(const ContactCoefficients& c,
                                                            double effectiveMass) {
    return effectiveMass * c.gammaT / c.kt;
  }
  /// Elastic energy of the tangential spring: f k_t |Delta s_t|^2 / 2 [m g d].
  static double tangentialEnergy(double kt, double overlap, double contactDiameter,
                                 double spring2) {
    return 0.5 * Law::scale(overlap, contactDiameter) * kt * spring2;
  }
  /// The normal stiffness d|F_n|/d delta without damping [m g / d] (critical time step,
  /// linearised probes): p k_n f(delta/d) for |F_n| ~ delta^p (Law::kForceExponent).
  static double normalStiffness(double kn, double overlap, double contactDiameter) {
    return Law::kForceExponent * kn * Law::scale(overlap, contactDiameter);
  }
};

/// Hooke (linear spring): f = 1, so |F_n| = k_n delta without damping.
struct HookeLaw : SpringDashpotLaw<HookeLaw> {
  static constexpr schema::ContactLaw kId = schema::ContactLaw::Hooke;
  static constexpr const char* kName = "hooke";
  /// p of |F_n| ~ delta^p: the stiffness p k_n f is k_n.
  static constexpr double kForceExponent = 1.0;
  /// f(delta/d) = 1, d = the sum of the radii (the diameter for equal spheres).
  [[gnu::always_inline]] static double scale(double /*overlap*/, double /*contactDiameter*/) {
    return 1.0;
  }
  /// Elastic energy of the normal spring: k_n delta^2 / 2 [m g d].
  static double normalEnergy(double kn, double overlap, double /*contactDiameter*/) {
    return 0.5 * kn * overlap * overlap;
  }
  /// Duration of an undamped head-on collision [tau]: half a period, pi sqrt(m_eff / k_n),
  /// whatever the speed.
  static double elasticCollisionTime(double kn, double effectiveMass, double /*contactDiameter*/,
                                     double /*speed*/) {
    return std::numbers::pi / std::sqrt(kn / effectiveMass);
  }
};

/// Hertz: f = sqrt(delta/d), so |F_n| = k_n delta^{3/2} / sqrt(d) without damping.
struct HertzLaw : SpringDashpotLaw<HertzLaw> {
  static constexpr schema::ContactLaw kId = schema::ContactLaw::Hertz;
  static constexpr const char* kName = "hertz";
  /// p of |F_n| ~ delta^p: the stiffness p k_n f is (3/2) k_n sqrt(delta/d).
  static constexpr double kForceExponent = 1.5;
  /// f(delta/d) = sqrt(delta/d), d = the sum of the radii.
  [[gnu::always_inline]] static double scale(double overlap, double contactDiameter) {
    return std::sqrt(overlap / contactDiameter);
  }
  /// Elastic energy: the integral of k_n x^{3/2} / sqrt(d) dx = (2/5) k_n delta^{5/2} / sqrt(d).
  static double normalEnergy(double kn, double overlap, double contactDiameter) {
    return 0.4 * kn * overlap * overlap * std::sqrt(overlap / contactDiameter);
  }
  /// Duration of an undamped head-on collision at relative speed v [tau], Hertz's estimate for
  /// |F| = K delta^{3/2}, K = k_n / sqrt(d): t = 3.2145 (m_eff / K)^{2/5} v^{-1/5} (Landau &
  /// Lifshitz, Theory of Elasticity, Sec. 9, problem).
  static double elasticCollisionTime(double kn, double effectiveMass, double contactDiameter,
                                     double speed) {
    return 3.2145 * std::pow(effectiveMass * std::sqrt(contactDiameter) / kn, 0.4) *
           std::pow(speed, -0.2);
  }
};

/// Every law of the engine, one alternative each.
using ContactLawModel = std::variant<HookeLaw, HertzLaw>;

#pragma GCC diagnostic push
#pragma GCC diagnostic error "-Wswitch"  // an enumerator without a law does not compile
/// The law type of a schema::ContactLaw (chosen once per run; dispatch with std::visit).
/// Throws schema::ConfigError for a value outside the enumeration.
constexpr ContactLawModel contactLawModel(schema::ContactLaw law) {
  switch (law) {
    case schema::ContactLaw::Hooke:
      return HookeLaw{};
    case schema::ContactLaw::Hertz:
      return HertzLaw{};
  }
  throw schema::ConfigError(
      "law", "law = " + std::to_string(static_cast<int>(law)) + " is not a contact law");
}
#pragma GCC diagnostic pop

namespace detail {
template <class Law>
constexpr bool lawMapsToItself() {
  return std::holds_alternative<Law>(contactLawModel(Law::kId));
}
template <class... Laws>
constexpr bool everyLawMapsToItself(std::variant<Laws...>*) {
  return (lawMapsToItself<Laws>() && ...);
}
}  // namespace detail
static_assert(detail::everyLawMapsToItself(static_cast<ContactLawModel*>(nullptr)),
              "every ContactLawModel alternative needs its case in contactLawModel");

/// Calls visit(Law{}) for every law of ContactLawModel, in its order (tables over all laws).
template <class Visitor>
void forEachContactLaw(Visitor&& visit) {
  [&]<class... Laws>(std::variant<Laws...>*) {
    (visit(Laws{}), ...);
  }(static_cast<ContactLawModel*>(nullptr));
}

/// The contact law of one contact, in the fixed order: normal spring + damping -> tangential
/// spring (integrated over dt and rotated into the tangent plane with Advance; only read
/// without) + damping -> Coulomb cap on spring and damping together (as LAMMPS gran/*/history).
/// Friction false (mu = 0): no tangential part; Damped false (gamma_t = 0): no tangential
/// dashpot. Branch-free: each branch is a select, so that it vectorises in a SIMD loop.
///
/// Inputs, all by value: the unit normal n from j (or the wall) to i, the overlap delta > 0
/// [d], the contact diameter d of f(delta/d) [d], m_eff [m], v_i - v_j [d/tau], the rolled
/// spin r_i w_i + r_j w_j [d/tau], the tangential spring Delta s_t [d]. Outputs go to `out`
/// at lane m (a SIMD lane of the pair loop's batch, or a single contact):
///   out.storeSpring(m, s) with Friction and Advance: the advanced spring;
///   out.storeForces(m, n, F_n, F_t, ratio) with Friction: the normal and tangential force on
///   i [m g] and |F_t| / (mu |F_n|) for a contact at the Coulomb limit (0 for the others,
///   which are below 1 by construction); out.storeNormalForce(m, F_n) without.
/// No aggregate is made per contact: inside an `omp simd` loop one would be kept in memory
/// per lane instead of in registers.
template <class Law, bool Friction, bool Damped, bool Advance, class Out>
[[gnu::always_inline]] inline void contactKernel(const ContactCoefficients& c, Out& out, int m,
                                                 double nx, double ny, double nz, double overlap,
                                                 double contactDiameter, double meff, double vx,
                                                 double vy, double vz, double wx, double wy,
                                                 double wz, double sx, double sy, double sz) {
  const double f = Law::scale(overlap, contactDiameter);
  // normal: spring and dashpot
  const double vn = vx * nx + vy * ny + vz * nz;
  const double normalForce = Law::normalForce(c, f, overlap, meff, vn);
  const double fnx = normalForce * nx, fny = normalForce * ny, fnz = normalForce * nz;
  if constexpr (!Friction) {
    out.storeNormalForce(m, fnx, fny, fnz);
  } else {
    // relative surface velocity: v_t - (r_i w_i + r_j w_j) x n
    const double vsx = (vx - vn * nx) - (wy * nz - wz * ny);
    const double vsy = (vy - vn * ny) - (wz * nx - wx * nz);
    const double vsz = (vz - vn * nz) - (wx * ny - wy * nx);
    if constexpr (Advance) {
      // integrate the spring, then rotate it into the current tangent plane
      sx += c.dt * vsx;
      sy += c.dt * vsy;
      sz += c.dt * vsz;
      const double sn = sx * nx + sy * ny + sz * nz;
      sx -= sn * nx;
      sy -= sn * ny;
      sz -= sn * nz;
    }
    // tangential: spring, then dashpot
    const double stiffness = Law::tangentialStiffness(c, f);
    double tx = -stiffness * sx, ty = -stiffness * sy, tz = -stiffness * sz;
    if constexpr (Damped) {
      const double g = Law::tangentialDamping(c, f, meff);
      tx -= g * vsx;
      ty -= g * vsy;
      tz -= g * vsz;
    }
    // Coulomb: rescale so that |F_t| = mu |F_n|, the dashpot included
    const double cap = c.mu * std::fabs(normalForce);
    const double ft2 = tx * tx + ty * ty + tz * tz;
    const bool capped = ft2 > cap * cap;
    const double capScale = cap / std::sqrt(ft2);  // 0/0 where not capped: selected away
    const double scale = capped ? capScale : 1.0;
    if constexpr (Advance) {
      // the spring that gives the capped force with the same dashpot part
      const bool rescale = capped & ((sx * sx + sy * sy + sz * sz) != 0.0);
      if constexpr (Damped) {
        const double h = Law::dampingOverStiffness(c, meff);
        const double hx = h * vsx, hy = h * vsy, hz = h * vsz;
        const double cx = scale * (sx + hx) - hx, cy = scale * (sy + hy) - hy,
                     cz = scale * (sz + hz) - hz;
        sx = rescale ? cx : sx;
        sy = rescale ? cy : sy;
        sz = rescale ? cz : sz;
      } else {
        const double cx = scale * sx, cy = scale * sy, cz = scale * sz;
        sx = rescale ? cx : sx;
        sy = rescale ? cy : sy;
        sz = rescale ? cz : sz;
      }
      out.storeSpring(m, sx, sy, sz);
    }
    tx *= scale;
    ty *= scale;
    tz *= scale;
    const double capOrOne = cap > 0.0 ? cap : 1.0;
    const double cappedRatio = std::sqrt(tx * tx + ty * ty + tz * tz) / capOrOne;
    const double ratio = (capped & (cap > 0.0)) ? cappedRatio : 0.0;
    out.storeForces(m, nx, ny, nz, fnx, fny, fnz, tx, ty, tz, ratio);
  }
}

}  // namespace granular::engine
