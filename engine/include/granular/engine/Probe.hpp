#pragma once
/// Two-body probes of a contact model, measured by running the engine itself:
/// the restitution of one head-on collision at a setting, the energy of one sustained contact,
/// and from both the stability map of velocity Verlet against dt and gamma_n dt.

#include <cstdint>
#include <string>
#include <vector>

#include "granular/engine/SceneSpec.hpp"
#include "granular/schema/SpeedAccuracy.hpp"

namespace granular::engine {

/// What one head-on binary collision did.
struct CollisionProbe {
  bool separated = false;    ///< the particles came apart again within the step budget
  bool refused = false;      ///< validation refused the setting (diagnostic says why)
  bool stopped = false;      ///< a runtime guard stopped the run (diagnostic says why)
  double restitution = 0.0;  ///< -v_rel(after) / v_rel(before) (valid when separated)
  double duration = 0.0;     ///< time in contact [tau] (valid when separated)
  double maxOverlap = 0.0;   ///< largest overlap seen [d]
  std::int64_t steps = 0;
  std::string diagnostic;
};

/// Two equal free spheres (no gravity, no walls, mu = 0) meet head-on with relative speed
/// `speed` [d/tau] under `model`'s law, kn, gamma_n, dt, overlap bound and check interval; the
/// contact opens half a step after the start. Validation and the runtime guards act as in a
/// job (set model.allowUnstableTimeStep to measure past the limit). The contact opens `phase`
/// of a step after the start (in [0, 1)). Gives up after maxSteps.
CollisionProbe binaryCollision(const SceneSpec& model, double speed, std::int64_t maxSteps = 200000,
                               double phase = 0.5);

/// The restitution of a setting, averaged over `phases` evenly spaced contact phases (a single
/// collision at a coarse dt depends on where in a step the contact opens).
struct RestitutionProbe {
  double restitution = 0.0;  ///< mean over the phases (NaN if any did not separate)
  double spread = 0.0;       ///< largest minus smallest over the phases
  bool stopped = false;      ///< a guard stopped at least one (diagnostic says why)
  bool refused = false;
  std::string diagnostic;
  std::vector<double> values;  ///< per phase
};
RestitutionProbe restitution(const SceneSpec& model, double speed, int phases = 8,
                             std::int64_t maxSteps = 200000);

/// What one sustained contact did.
struct ContactProbe {
  bool stopped = false;  ///< a runtime guard stopped the run
  /// Peak oscillation energy (elastic energy above the equilibrium's) over the last tenth of
  /// the run over that of the second tenth: ~1 while velocity Verlet is stable and the mode
  /// undamped (its shadow energy bounds the amplitude), < 1 damped, > 1 unstable.
  double energyGrowth = 0.0;
  std::int64_t steps = 0;
  std::string diagnostic;
};

/// One mobile sphere held between two frozen ones along x, each contact pre-compressed by
/// `overlap` [d], released at the equilibrium with a speed that swings it by 1e-3 of the
/// overlap: a contact that never opens, a linear (Hooke) or linearised (Hertz) oscillator of
/// omega^2 = 2 k_eff / m, the two-body mode of the pair. Runs `steps` steps with model's law,
/// kn, gamma_n (the caller halves gamma_n to match the pair: two contacts of m_eff = m), dt and
/// guards, and reports how the oscillation energy changed.
ContactProbe sustainedContact(const SceneSpec& model, double overlap, std::int64_t steps);

/// The grid and probes of a stability map.
struct StabilityMapOptions {
  double kn = 2e5;
  double impactSpeed = 1.0;  ///< of a linear law's collisions (a nonlinear law, Hertz: the
                             ///< speed that reaches the sustained contact's overlap, half the
                             ///< overlap bound)
  std::vector<double> dtFractions;  ///< dt / (2/omega); empty: 0.05, 0.10, ..., 1.20
  std::vector<double>
      gammaDts;      ///< gamma_n dt rows; empty: 0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.8
  int periods = 40;  ///< length of the sustained-contact runs
  double energyThreshold = 1.1;  ///< energy growth above this counts as growing
  int bisections = 12;           ///< refinements of each boundary between grid points
  int phases = 8;                ///< contact phases each restitution is averaged over
};

/// The stability map for every contact law (ContactLawModel; Hooke and Hertz): for each (dt /
/// (2/omega), gamma_n dt) the restitution of a binary collision against its reference (Hooke: the
/// damped oscillator exp(-gamma t_col/2); any other law: the same collision at dt = 0.002
/// (2/omega), or at smallestTimeStep where that is coarser), the energy growth and guard outcome
/// of a sustained contact, and whether validation refuses the dt; and per gamma_n dt row the dt
/// where each first happens (bisected between grid points), with sqrt(1 - gamma_eff dt / 2), the
/// exact limit of velocity Verlet with the half-step velocity in the damping, beside them.
schema::StabilityMap stabilityMap(const StabilityMapOptions& options = {});

/// The contact time of a head-on collision at `speed` under model's law, kn and gamma_n,
/// measured at dt = t/2000 of the elastic estimate, or at smallestTimeStep where that is coarser
/// [tau]. Used to put dt in steps per collision.
double collisionTime(const SceneSpec& model, double speed = 1.0);

}  // namespace granular::engine
