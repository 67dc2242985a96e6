// Two-body probes and the stability map. Every number comes from running the engine:
// Simulation with two or three particles, its own validation and runtime guards; what a law
// contributes (stiffness, energy, collision time) is its own code in ContactLaws.hpp.

#include "granular/engine/Probe.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <type_traits>
#include <variant>

#include "granular/engine/ContactLaws.hpp"
#include "granular/engine/Errors.hpp"
#include "granular/engine/Simulation.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::engine {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Swing of the sustained contact, as a fraction of its pre-compression: small, so that an
/// unstable mode grows by ~1e6 in energy before the contact can open (and the overlap guard,
/// at twice the pre-compression, stops it) rather than saturating.
constexpr double kContactAmplitude = 1e-3;

/// Free space: periodic x, y of 20 d, no base, no gravity, frictionless (a head-on contact has
/// no tangential part).
SceneSpec freeSpace(const SceneSpec& model) {
  SceneSpec s = model;
  s.scene = SceneKind::PeriodicFlat;
  s.lx = s.ly = 20.0;
  s.periodicZ = false;
  s.baseWall = false;
  s.gravity = 0.0;
  s.mu = 0.0;
  s.gammaT = 0.0;
  s.threads = 1;
  return s;
}

double gap(const V3& a, const V3& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz) - 1.0;
}

/// The relative speed at which an elastic collision of two unit spheres under Law reaches the
/// peak overlap delta: Law's elastic energy at delta = (1/2) m_eff v^2, m_eff = 1/2.
template <class Law>
double speedForPeakOverlap(double kn, double delta) {
  return std::sqrt(4.0 * Law::normalEnergy(kn, delta, 1.0));
}

}  // namespace

CollisionProbe binaryCollision(const SceneSpec& model, double speed, std::int64_t maxSteps,
                               double phase) {
  const SceneSpec spec = freeSpace(model);
  CollisionProbe out;
  ParticleState a, b;
  a.position = {9.0, 10.0, 10.0};
  // the contact opens `phase` of a step after the start: the same phase at every dt
  b.position = {10.0 + phase * speed * spec.dt, 10.0, 10.0};
  a.velocity = {0.5 * speed, 0.0, 0.0};
  b.velocity = {-0.5 * speed, 0.0, 0.0};
  try {
    Simulation sim(spec, {a, b});
    double tIn = -1.0, previous = gap(sim.position(0), sim.position(1));
    for (std::int64_t k = 0; k < maxSteps; ++k) {
      sim.step(1);
      ++out.steps;
      out.maxOverlap = std::max(out.maxOverlap, sim.maxOverlap());
      const double g = gap(sim.position(0), sim.position(1));
      const double t = sim.time();
      if (tIn < 0.0 && previous >= 0.0 && g < 0.0) tIn = t - spec.dt * g / (g - previous);
      if (tIn >= 0.0 && previous < 0.0 && g >= 0.0) {
        out.duration = t - spec.dt * g / (g - previous) - tIn;
        out.separated = true;
        break;
      }
      previous = g;
    }
    if (out.separated) {
      // one more step, then the guards' check, as a job would end
      sim.step(1);
      out.restitution = -(sim.velocity(0).x - sim.velocity(1).x) / speed;
      sim.step(spec.checkInterval - sim.stepCount() % spec.checkInterval);
    }
  } catch (const schema::ConfigError& e) {
    out.refused = true;
    out.separated = false;
    out.diagnostic = e.what();
  } catch (const SimulationError& e) {
    out.stopped = true;
    out.separated = false;
    out.diagnostic = e.what();
  }
  return out;
}

RestitutionProbe restitution(const SceneSpec& model, double speed, int phases,
                             std::int64_t maxSteps) {
  RestitutionProbe out;
  double sum = 0.0, lo = INFINITY, hi = -INFINITY;
  bool all = true;
  for (int k = 0; k < phases; ++k) {
    const CollisionProbe c = binaryCollision(model, speed, maxSteps, (k + 0.5) / phases);
    if (c.refused) {
      out.refused = true;
      out.diagnostic = c.diagnostic;
    }
    if (c.stopped) {
      out.stopped = true;
      out.diagnostic = c.diagnostic;
    }
    if (!c.separated) {
      all = false;
      continue;
    }
    out.values.push_back(c.restitution);
    sum += c.restitution;
    lo = std::min(lo, c.restitution);
    hi = std::max(hi, c.restitution);
  }
  out.restitution = all && phases > 0 ? sum / phases : kNaN;
  out.spread = all && phases > 0 ? hi - lo : kNaN;
  return out;
}

ContactProbe sustainedContact(const SceneSpec& model, double overlap, std::int64_t steps) {
  const SceneSpec spec = freeSpace(model);
  ContactProbe out;
  // the linearised mode: two springs of stiffness dF/d(delta) on a mass m = 1
  const double stiffness =
      std::visit([&]<class Law>(Law) { return Law::normalStiffness(spec.kn, overlap, 1.0); },
                 contactLawModel(spec.law));
  const double omega = std::sqrt(2.0 * stiffness);
  ParticleState left, middle, right;
  left.position = {10.0 - (1.0 - overlap), 10.0, 10.0};
  middle.position = {10.0, 10.0, 10.0};
  right.position = {10.0 + (1.0 - overlap), 10.0, 10.0};
  middle.velocity = {kContactAmplitude * overlap * omega, 0.0, 0.0};
  try {
    Simulation sim(spec, {middle}, {left, right});
    // the elastic energy above the equilibrium's peaks at the turning points; compare its peak
    // over the last tenth of the run with that over the second tenth (the first holds the start)
    const double equilibrium = sim.potentialEnergy();
    const std::int64_t window = std::max<std::int64_t>(1, steps / 10);
    double early = 0.0, late = 0.0;
    for (std::int64_t k = 0; k < steps; ++k) {
      sim.step(1);
      ++out.steps;
      const double elastic = sim.potentialEnergy() - equilibrium;
      if (k >= window && k < 2 * window) early = std::max(early, elastic);
      if (k >= steps - window) late = std::max(late, elastic);
    }
    out.energyGrowth = early > 0.0 ? late / early : kNaN;
  } catch (const schema::ConfigError& e) {
    out.stopped = true;
    out.diagnostic = e.what();
    out.energyGrowth = kNaN;
  } catch (const SimulationError& e) {
    out.stopped = true;
    out.diagnostic = e.what();
    out.energyGrowth = std::numeric_limits<double>::infinity();
  }
  return out;
}

double collisionTime(const SceneSpec& model, double speed) {
  // a first estimate from the elastic law (m_eff = 1/2, d = 1), then a measurement at 2000
  // steps per collision, or at the finest step validation accepts where that is coarser
  const double estimate = std::visit(
      [&]<class Law>(Law) { return Law::elasticCollisionTime(model.kn, 0.5, 1.0, speed); },
      contactLawModel(model.law));
  SceneSpec fine = model;
  fine.dt = std::max(estimate / 2000.0, smallestTimeStep(fine));
  const CollisionProbe c = binaryCollision(fine, speed, 1'000'000);
  return c.separated ? c.duration : estimate;
}

namespace {

struct LawSetup {
  ContactLaw law;
  double dtUnit;         ///< 2/omega
  double overlap;        ///< the sustained contact's pre-compression [d]
  double dampingFactor;  ///< f(delta/d) at that overlap: the law damps with f m_eff gamma_n
  double speed;          ///< of the binary collisions [d/tau]
};

/// Law's row of the map: the sustained contact pre-compressed by `overlap`, omega^2 = 2 k_eff
/// with k_eff = Law::normalStiffness there; a linear law collides at o.impactSpeed, a
/// nonlinear one at the speed whose elastic peak overlap is `overlap`.
template <class Law>
LawSetup lawSetup(const StabilityMapOptions& o, double overlap) {
  const double stiffness = Law::normalStiffness(o.kn, overlap, 1.0);
  const double speed =
      Law::kForceExponent == 1.0 ? o.impactSpeed : speedForPeakOverlap<Law>(o.kn, overlap);
  return {Law::kId, 2.0 / std::sqrt(2.0 * stiffness), overlap, Law::scale(overlap, 1.0), speed};
}

SceneSpec probeModel(const StabilityMapOptions& o, const LawSetup& law, double x, double y) {
  SceneSpec s;
  s.law = law.law;
  s.kn = o.kn;
  s.kt = 2.0 / 7.0 * o.kn;
  s.dt = x * law.dtUnit;
  s.gammaN = y / s.dt;
  s.mu = 0.0;
  s.gammaT = 0.0;
  return s;
}

bool refusedAt(const StabilityMapOptions& o, const LawSetup& law, double x, double y,
               std::string* diagnostic = nullptr) {
  SceneSpec s = freeSpace(probeModel(o, law, x, y));
  s.allowUnstableTimeStep = false;
  try {
    validateScene(s);
    return false;
  } catch (const schema::ConfigError& e) {
    if (diagnostic) *diagnostic = e.what();
    return true;
  }
}

/// The restitution a collision of the setting should have: for the linear spring the damped
/// oscillator's exp(-gamma t_col / 2) in closed form; for any other law the same collision
/// measured at dt = 0.002 (2/omega), or at the finest step validation accepts
/// (smallestTimeStep) where that is coarser.
double referenceRestitution(const StabilityMapOptions& o, const LawSetup& law, double x, double y) {
  const double dt = x * law.dtUnit;
  const double gamma = y / dt;
  const bool linear = std::visit([]<class Law>(Law) { return std::is_same_v<Law, HookeLaw>; },
                                 contactLawModel(law.law));
  if (linear) {
    const double omega2 = 2.0 * o.kn - 0.25 * gamma * gamma;
    if (omega2 <= 0.0) return kNaN;  // overdamped: no bounce in continuous time
    return std::exp(-0.5 * gamma * std::numbers::pi / std::sqrt(omega2));
  }
  SceneSpec fine = probeModel(o, law, 0.002, 0.0);
  fine.dt = std::max(fine.dt, smallestTimeStep(fine));
  fine.gammaN = gamma;
  fine.allowUnstableTimeStep = true;
  return restitution(fine, law.speed, 1, 2'000'000).restitution;
}

/// Mean absolute relative error of the per-phase restitutions; NaN if any did not separate.
double restitutionError(const RestitutionProbe& r, double reference) {
  if (!std::isfinite(r.restitution) || r.values.empty()) return kNaN;
  double sum = 0.0;
  for (double e : r.values) sum += std::abs(e / reference - 1.0);
  return sum / static_cast<double>(r.values.size());
}

std::int64_t contactSteps(const StabilityMapOptions& o, double x) {
  // omega dt = 2x: a period is pi/x steps
  return std::max<std::int64_t>(
      400, static_cast<std::int64_t>(std::ceil(o.periods * std::numbers::pi / x)));
}

schema::StabilityPoint evaluate(const StabilityMapOptions& o, const LawSetup& law, double x,
                                double y) {
  schema::StabilityPoint p;
  p.dtFraction = x;
  p.gammaDt = y;
  p.refused = refusedAt(o, law, x, y, &p.diagnostic);
  SceneSpec s = probeModel(o, law, x, y);
  s.allowUnstableTimeStep = true;
  p.restitutionReference = referenceRestitution(o, law, x, y);
  const RestitutionProbe r = restitution(s, law.speed, o.phases, 20000);
  p.restitution = r.restitution;
  p.restitutionError = restitutionError(r, p.restitutionReference);
  p.collisionStopped = r.stopped;
  if (r.stopped) p.diagnostic = r.diagnostic;
  SceneSpec held = s;
  held.gammaN = 0.5 * s.gammaN;  // two contacts of m_eff = m damp the mode like one pair contact
  const ContactProbe h = sustainedContact(held, law.overlap, contactSteps(o, x));
  p.energyGrowth = h.energyGrowth;
  p.stopped = h.stopped;
  if (h.stopped) p.diagnostic = h.diagnostic;
  return p;
}

/// The smallest x in the grid's range where `holds` first becomes true, bisected between the
/// last grid point where it did not and the first where it did; NaN when it never holds.
template <class Predicate>
double boundary(const std::vector<double>& grid, int bisections, Predicate holds) {
  for (std::size_t k = 0; k < grid.size(); ++k) {
    if (!holds(grid[k])) continue;
    if (k == 0) return grid[0];
    double lo = grid[k - 1], hi = grid[k];
    for (int it = 0; it < bisections; ++it) {
      const double mid = 0.5 * (lo + hi);
      (holds(mid) ? hi : lo) = mid;
    }
    return 0.5 * (lo + hi);
  }
  return kNaN;
}

}  // namespace

schema::StabilityMap stabilityMap(const StabilityMapOptions& options) {
  StabilityMapOptions o = options;
  if (o.dtFractions.empty()) {
    for (int k = 1; k <= 24; ++k) o.dtFractions.push_back(0.05 * k);
  }
  if (o.gammaDts.empty()) o.gammaDts = {0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.8};
  schema::StabilityMap map;
  map.energyThreshold = o.energyThreshold;
  map.periods = o.periods;
  map.overlapBound = SceneSpec{}.overlapBound;
  // the sustained contact is pre-compressed to half the overlap bound: growth past the
  // contact's opening trips the overlap guard. A nonlinear law's omega is taken at that
  // overlap, and its collisions are made at the speed whose elastic peak overlap it is.
  const double overlap = 0.5 * map.overlapBound;
  std::vector<LawSetup> laws;
  forEachContactLaw([&]<class Law>(Law) { laws.push_back(lawSetup<Law>(o, overlap)); });
  for (const LawSetup& law : laws) {
    schema::StabilityLaw out;
    out.law = law.law;
    out.kn = o.kn;
    out.dtUnit = law.dtUnit;
    out.referenceOverlap = law.overlap;
    out.impactSpeed = law.speed;
    for (double y : o.gammaDts) {
      for (double x : o.dtFractions) out.points.push_back(evaluate(o, law, x, y));
      schema::StabilityBoundaries b;
      b.gammaDt = y;
      auto restitutionAbove = [&](double limit) {
        return [&, limit](double x) {
          SceneSpec s = probeModel(o, law, x, y);
          s.allowUnstableTimeStep = true;
          const RestitutionProbe r = restitution(s, law.speed, o.phases, 20000);
          if (!std::isfinite(r.restitution)) return r.stopped;  // stuck (overdamped): no verdict
          return restitutionError(r, referenceRestitution(o, law, x, y)) >= limit;
        };
      };
      auto contact = [&](double x) {
        SceneSpec s = probeModel(o, law, x, y);
        s.allowUnstableTimeStep = true;
        s.gammaN *= 0.5;
        return sustainedContact(s, law.overlap, contactSteps(o, x));
      };
      b.restitution1 = boundary(o.dtFractions, o.bisections, restitutionAbove(0.01));
      b.restitution10 = boundary(o.dtFractions, o.bisections, restitutionAbove(0.10));
      b.energyGrows = boundary(o.dtFractions, o.bisections, [&](double x) {
        const ContactProbe h = contact(x);
        return h.stopped || h.energyGrowth > o.energyThreshold;
      });
      b.blowUp =
          boundary(o.dtFractions, o.bisections, [&](double x) { return contact(x).stopped; });
      b.refused =
          boundary(o.dtFractions, o.bisections, [&](double x) { return refusedAt(o, law, x, y); });
      const double effective = law.dampingFactor * y;
      b.analytic = effective < 2.0 ? std::sqrt(1.0 - 0.5 * effective) : 0.0;
      out.boundaries.push_back(b);
    }
    map.laws.push_back(std::move(out));
  }
  return map;
}

}  // namespace granular::engine
