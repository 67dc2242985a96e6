#include "granular/engine/SceneSpec.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>
#include <variant>

#include "granular/engine/ContactLaws.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::engine {

SceneSpec sceneSpecFromJob(const schema::JobSpec& job) {
  const schema::JobSpec r = job.resolved();
  SceneSpec s;
  s.scene = r.scene;
  s.lx = r.box[0];
  s.ly = r.box[1];
  s.cylinderDiameter = r.diameter;
  s.law = r.law;
  s.mu = r.mu;
  s.kn = r.kn;
  s.kt = r.kt;
  s.gammaN = r.gammaN;
  s.gammaT = r.gammaT;
  s.dt = r.dt;
  s.n = r.n;
  s.seed = r.seed;
  s.threads = r.threads;
  s.fill = r.fill;
  s.settle = r.settle;
  return s;
}

namespace {

/// Stability limit of velocity Verlet for x'' + gamma x' + omega^2 x = 0.
double verletLimit(double omega2, double gamma) {
  if (omega2 <= 0.0) return INFINITY;
  const double omega = std::sqrt(omega2);
  const double zeta = gamma / (2.0 * omega);
  return 2.0 / omega * (std::sqrt(1.0 + zeta * zeta) - zeta);
}

}  // namespace

double criticalTimeStep(const SceneSpec& s) {
  // equal spheres of mass m = 1 and diameter d = 1 (the units d = m = g = 1); I = m d^2 / 10
  const double m = 1.0, radius = 0.5, inertia = 0.1;
  // the law's scale f and its stiffness d|F_n|/d delta = p k_n f at the largest overlap allowed
  // (Hooke: f = 1, p = 1; Hertz: f = sqrt(delta/d), p = 3/2)
  const auto [f, stiffness] = std::visit(
      [&]<class Law>(Law) {
        return std::pair{Law::scale(s.overlapBound, 1.0), Law::kForceExponent};
      },
      contactLawModel(s.law));
  double dtc = INFINITY;
  // normal modes: particle-particle (m_eff = m/2) and particle-wall (m_eff = m)
  for (double invMeff : {2.0 / m, 1.0 / m}) {
    dtc = std::min(dtc, verletLimit(stiffness * f * s.kn * invMeff, f * s.gammaN));
  }
  if (s.mu > 0.0) {
    // tangential modes, rotation included: 1/m + r^2/I per body
    const double perBody = 1.0 / m + radius * radius / inertia;
    // (inverse tangential mass, translational m_eff of the damping term)
    const double modes[2][2] = {{2.0 * perBody, 0.5 * m}, {perBody, m}};
    for (const auto& mode : modes) {
      dtc = std::min(dtc, verletLimit(f * s.kt * mode[0], f * s.gammaT * mode[1] * mode[0]));
    }
  }
  return dtc;
}

namespace {
/// How the critical time step's stiffness is taken, for its error message: "hooke", or a law
/// with an overlap-dependent stiffness "at the largest overlap allowed" (e.g. "hertz at 5%
/// overlap").
template <class Law>
std::string stiffestContact(double overlapBound) {
  if constexpr (Law::kForceExponent == 1.0) {
    return Law::kName;
  } else {
    std::ostringstream text;
    text << Law::kName << " at " << overlapBound * 100.0 << "% overlap";
    return text.str();
  }
}

void need(bool ok, const char* field, const std::string& message) {
  if (!ok) throw schema::ConfigError(field, message);
}
std::string str(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}
}  // namespace

double smallestTimeStep(const SceneSpec& s) {
  const double collision =
      std::visit([&]<class Law>(Law) { return Law::elasticCollisionTime(s.kn, 0.5, 1.0, 1.0); },
                 contactLawModel(s.law));
  return collision / kMaxStepsPerCollision;
}

void validateScene(const SceneSpec& s) {
  // the ranges of the physical parameters are JobSpec::validate's; these are the engine's own
  // invariants: the neighbour skin, a box that fits the cell grid, and a stable time step
  need(s.skin > 0.0 && s.skin <= 0.3, "skin", "skin = " + str(s.skin) + " must be in (0, 0.3]");
  const double cutoff = 1.0 + s.skin;
  if (s.scene == SceneKind::Cylinder) {
    need(s.cylinderDiameter >= 4.0, "diameter",
         "diameter = " + str(s.cylinderDiameter) + " must be >= 4");
  } else {
    need(s.lx >= 3.0 * cutoff, "box", "box Lx = " + str(s.lx) + " must be >= " + str(3 * cutoff));
    need(s.ly >= 3.0 * cutoff, "box", "box Ly = " + str(s.ly) + " must be >= " + str(3 * cutoff));
  }
  if (s.periodicZ) need(s.lz >= 3.0 * cutoff, "lz", "lz = " + str(s.lz) + " is too small");
  // the critical time step needs a stiffness and a positive step
  need(s.kn > 0.0, "kn", "kn = " + str(s.kn) + " must be > 0");
  need(std::isfinite(s.dt) && s.dt > 0.0, "dt", "dt = " + str(s.dt) + " must be > 0");
  const double dtc = criticalTimeStep(s);
  if (s.dt >= dtc && !s.allowUnstableTimeStep) {
    throw schema::ConfigError(
        "dt", "dt = " + str(s.dt) + " is unstable: the critical time step of this job is " +
                  str(dtc) + " tau (velocity Verlet, 2/omega with damping, " +
                  std::visit([&]<class Law>(Law) { return stiffestContact<Law>(s.overlapBound); },
                             contactLawModel(s.law)) +
                  ", kn = " + str(s.kn) + "); choose dt < " + str(dtc));
  }
  // and a step that resolves something: at least kMaxStepsPerCollision^-1 of the binary
  // collision time (elastic estimate, m_eff = 1/2, d = 1, impact at 1 sqrt(g d)), and a run
  // whose step count fits an int64 with room to spare
  const double dtMin = smallestTimeStep(s);
  if (s.dt < dtMin) {
    throw schema::ConfigError(
        "dt", "dt = " + str(s.dt) + " is below the smallest time step of this job, " + str(dtMin) +
                  " tau (1/" + str(kMaxStepsPerCollision) + " of the binary collision time " +
                  str(dtMin * kMaxStepsPerCollision) + " tau); choose dt >= " + str(dtMin));
  }
  const double steps = s.settle.maxTime / s.dt;
  need(std::isfinite(steps) && steps <= kMaxRunSteps, "settle.max_time",
       "settle.max_time / dt = " + str(steps) + " steps is more than a run may take (" +
           str(kMaxRunSteps) + ")");
}

}  // namespace granular::engine
