#pragma once
/// Simulation: the DEM engine. Monodisperse or not, frictional or not, spheres under gravity
/// with Hooke or Hertz contacts, tangential spring history with Coulomb truncation, velocity
/// Verlet for translation and rotation (as LAMMPS fix nve/sphere), cells + Verlet lists.
/// It knows nothing of JSON, HTTP or SQLite: a SceneSpec in, a schema::Packing out.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "granular/engine/Random.hpp"
#include "granular/engine/SceneSpec.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::engine {

/// A plain 3-vector for the engine's arrays (array-of-structures; 24 bytes, contiguous).
struct V3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

/// Initial state of one particle when a scene is built by hand (tests, LAMMPS import).
struct ParticleState {
  V3 position;
  V3 velocity;
  V3 spin;
  double radius = 0.5;
  double mass = 1.0;
};

/// Why a run ended.
/// (A new way to end goes before StepLimit, which stays last, and gets its name in runEndName.)
enum class RunEnd {
  Running,
  SettledKinetic,
  SettledStructural,
  SettledEnergy,
  TimeLimit,
  Cancelled,
  StepLimit
};
/// "kinetic", "structural", "energy", "time_limit", "cancelled", "step_limit", "running".
const char* runEndName(RunEnd end);
/// True for the ends by a settle criterion (kinetic, structural, energy).
constexpr bool isSettled(RunEnd end) {
  return end == RunEnd::SettledKinetic || end == RunEnd::SettledStructural ||
         end == RunEnd::SettledEnergy;
}

/// What a progress callback sees.
struct Progress {
  std::int64_t step = 0;
  std::int64_t stepsMax = 0;        ///< steps at the time limit
  double time = 0.0;                ///< [tau]
  double kineticPerParticle = 0.0;  ///< [m g d]
  double particleStepsPerSecond = 0.0;
  double maxOverlap = 0.0;  ///< largest overlap seen since the last report [d]
};

/// Callbacks of a long run; each may be empty. `cancelled` is polled every progress interval
/// and ends the run with RunEnd::Cancelled; `checkpoint` is called every checkpointEvery steps.
struct RunCallbacks {
  std::function<void(const Progress&)> progress;
  std::function<bool()> cancelled;
  std::function<void(std::int64_t step)> checkpoint;
  std::int64_t progressEvery = 10000;
  std::int64_t checkpointEvery = 0;  ///< 0: never
};

/// Run metrics for the `run` block of results.
struct RunMetrics {
  std::int64_t steps = 0;
  double wallSeconds = 0.0;
  double particleStepsPerSecond = 0.0;
  int threads = 1;
  RunEnd end = RunEnd::Running;
  double time = 0.0;
  std::int64_t neighbourBuilds = 0;
  std::int64_t fusedSteps = 0;  ///< steps run as one sweep (SceneSpec::fusedSteps), this process
};

/// The model a simulation integrates, as the engine selected it at construction (the
/// `run.model` block of a job's results): the force kernel, what is integrated and
/// which boundaries exist. Mirrors State::selectKernels and the integrator's own tests.
struct ModelDescription {
  ContactLaw law = ContactLaw::Hooke;
  bool friction = false;           ///< kernel with tangential springs and torques (mu != 0)
  bool tangentialDamping = false;  ///< the gamma_t term is compiled in (friction, gamma_t != 0)
  bool rotation = false;           ///< spins are integrated (mu > 0)
  bool periodicX = false, periodicY = false, periodicZ = false;
  bool baseWall = false;      ///< the flat base plane z = 0
  bool cylinderWall = false;  ///< the cylinder wall
  std::size_t frozen = 0;     ///< frozen particles (the rough base): in contacts, never integrated
  std::size_t mobile = 0;
  double dt = 0.0;                ///< [tau]
  double criticalTimeStep = 0.0;  ///< the two-body limit the run was validated against [tau]
};

class Simulation {
 public:
  /// A pour: builds the scene (and a rough base from the seed), places spec.n
  /// particles at random without overlap in a dilute column at volume fraction spec.fill,
  /// at rest. Throws schema::ConfigError for a bad spec or an unstable dt.
  static Simulation pour(const SceneSpec& spec);

  /// A scene with the given mobile and frozen particles (ids: mobile 0.., then frozen).
  Simulation(const SceneSpec& spec, const std::vector<ParticleState>& mobile,
             const std::vector<ParticleState>& frozen = {});

  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;
  ~Simulation();

  /// Advances `steps` steps, also after run() has ended (settled, time limit): the settle
  /// criteria are not applied. Throws SimulationError on NaN, overlap beyond the bound or a
  /// kinetic-energy blow-up (checked every spec.checkInterval steps).
  void step(std::int64_t steps);

  /// Runs until the pour is settled (criteria of spec.settle), the time limit, cancellation,
  /// or `maxSteps` more steps (if > 0). Returns why it ended.
  RunEnd run(const RunCallbacks& callbacks = {}, std::int64_t maxSteps = 0);

  /// Rebuilds the neighbour list now (springs carried over); for tools and benchmarks.
  void rebuildNeighbours();
  /// Recomputes the forces of the current state without advancing any spring (as before the
  /// first step); for tools and benchmarks.
  void evaluateForces();

  /// The packing now: particles ordered by id and every contact with forces evaluated from
  /// the current state without advancing any spring.
  schema::Packing packing() const;

  // --- state access (by id) ---
  std::size_t mobileCount() const;
  std::size_t frozenCount() const;
  V3 position(std::int64_t id) const;  ///< unwrapped into the periodic cell
  V3 velocity(std::int64_t id) const;
  V3 spin(std::int64_t id) const;
  V3 force(std::int64_t id) const;  ///< total force of the last step (gravity included)
  void setVelocity(std::int64_t id, const V3& v);
  void setSpin(std::int64_t id, const V3& w);

  std::int64_t stepCount() const;
  double time() const;
  /// Sum of m v^2/2 + I w^2/2 over mobile particles [m g d].
  double kineticEnergy() const;
  /// Gravitational energy m g z of mobile particles plus the elastic energy of all normal
  /// overlaps and tangential springs [m g d].
  double potentialEnergy() const;
  /// Total linear momentum of mobile particles.
  V3 momentum() const;
  /// Largest overlap over the last step [d].
  double maxOverlap() const;
  /// Largest ratio |F_t| / (mu |F_n|) over the contacts that reached the Coulomb limit since
  /// the start (0 if none, or mu = 0); the cap keeps it <= 1 up to round-off.
  double maxCoulombRatio() const;
  const SceneSpec& spec() const;
  RunMetrics metrics() const;
  /// The model this simulation integrates (kernel, integrated degrees of freedom, boundaries).
  ModelDescription model() const;

  /// Writes the whole state (positions, velocities, spins, forces, contact histories,
  /// neighbour list, RNG, step, settle monitor) so that restore() continues bitwise
  /// identically. `fingerprint` (e.g. the canonical spec) is stored and checked on restore.
  /// The file is written to PATH.tmp, flushed and renamed: a crash leaves the old one.
  void checkpoint(const std::string& path, const std::string& fingerprint) const;
  /// Rebuilds a simulation from a checkpoint; throws std::runtime_error if the file is
  /// unreadable, truncated, of another version, or its fingerprint differs.
  static Simulation restore(const std::string& path, const std::string& fingerprint);

  /// The engine's internal state (opaque; defined in engine/src/State.hpp).
  struct State;

 private:
  explicit Simulation(std::unique_ptr<State> state);
  std::unique_ptr<State> m_state;
};

}  // namespace granular::engine
