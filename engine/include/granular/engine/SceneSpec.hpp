#pragma once
/// The engine's typed input: one scene, its contact model and the pour protocol.

#include <cstdint>

#include "granular/schema/JobSpec.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::engine {

using schema::ContactLaw;
using schema::SceneKind;
using schema::SettleSpec;

/// Everything the engine needs to build and run a scene. Units d = m = g = 1.
/// Defaults are the paper's (Silbert, Grest & Landry 2002, Sec. II).
struct SceneSpec {
  SceneKind scene = SceneKind::PeriodicRough;
  double lx = 10.0;                ///< periodic length in x [d]
  double ly = 10.0;                ///< periodic length in y [d]
  double cylinderDiameter = 20.0;  ///< cylinder wall diameter D [d]
  /// Tests only: periodic in z as well, with length lz and no base (a bulk box).
  bool periodicZ = false;
  double lz = 10.0;
  /// The flat base plane at z = 0 (always present in the three product scenes; under a
  /// rough base it is a backstop that no particle should reach).
  bool baseWall = true;

  ContactLaw law = ContactLaw::Hooke;
  double mu = 0.5;
  double kn = 2e5;
  double kt = 2.0 / 7.0 * 2e5;  ///< written as JobSpec resolves it, so both give the same bits
  double gammaN = 50.0;
  double gammaT = 0.0;
  double dt = 1e-4;
  double gravity = 1.0;  ///< g along -z [d/tau^2]

  std::int64_t n = 2000;  ///< mobile particles of a pour
  std::uint64_t seed = 1;
  int threads = 1;
  double fill = 0.3;  ///< volume fraction of the dilute column the pour starts from
  SettleSpec settle;

  double skin = 0.15;          ///< Verlet skin [d]; the list is rebuilt after skin/2 of travel
  double overlapBound = 0.05;  ///< a run stops when any overlap exceeds this [d]
  int checkInterval = 100;     ///< steps between invariant checks (NaN, overlap, energy)
  int sortEvery = 20;  ///< renumber particles in cell order every this many list builds (0: never)
  /// A step that does not rebuild the list runs as one sweep (kick + drift just ahead of the
  /// pair rows, the closing kick just behind); false: pass by pass. A speed setting only: the
  /// result is bitwise the same.
  bool fusedSteps = true;
  /// Probes only (the stability map, tests): accept dt at or above criticalTimeStep so that
  /// the instability itself and the runtime guards can be measured. Never set for a job.
  bool allowUnstableTimeStep = false;
};

/// Maps a resolved JobSpec onto a SceneSpec (the worker's only translation step).
SceneSpec sceneSpecFromJob(const schema::JobSpec& job);

/// Critical time step of velocity Verlet for the stiffest two-body mode of the scene:
/// dt_c = (2/omega)(sqrt(1 + zeta^2) - zeta), zeta = gamma / (2 omega), over the normal and
/// (if mu > 0) tangential modes of particle-particle and particle-wall contacts. Hooke is
/// exact; Hertz uses the stiffness at the largest overlap a run may reach (overlapBound).
double criticalTimeStep(const SceneSpec& spec);

/// The finest time step a job may take: this many steps per binary collision time.
inline constexpr double kMaxStepsPerCollision = 1000.0;
/// The most steps a run may take (settle.max_time / dt); far inside an int64.
inline constexpr double kMaxRunSteps = 1e12;

/// The finest time step validateScene accepts [tau]: the elastic binary collision time of the
/// scene's law (m_eff = 1/2, d = 1, impact at 1 sqrt(g d); ContactLaws.hpp) over
/// kMaxStepsPerCollision.
double smallestTimeStep(const SceneSpec& spec);

/// Checks the engine's own invariants: the skin in (0, 0.3], periodic lengths of at least three
/// neighbour cells, kn > 0, 0 < dt < criticalTimeStep, dt at least 1/kMaxStepsPerCollision of
/// the binary collision time and at most kMaxRunSteps steps (each message gives the limit). The
/// ranges of the physical parameters are JobSpec::validate's, checked when a job is parsed.
/// Throws schema::ConfigError naming the field.
void validateScene(const SceneSpec& spec);

}  // namespace granular::engine
