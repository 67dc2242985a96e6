#pragma once
// Internal state of a Simulation; shared by the engine's translation units only.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "granular/engine/Random.hpp"
#include "granular/engine/SceneSpec.hpp"
#include "granular/engine/Simulation.hpp"

namespace granular::engine {

inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(double s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline V3& operator+=(V3& a, const V3& b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline V3& operator-=(V3& a, const V3& b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
inline double dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// The half Verlet list in compressed rows: pairs (i, nbrJ[k]) for k in [start[i], start[i+1]),
/// with the periodic image of j given by a shift code and the tangential spring of the pair
/// (the spring seen from i; zero when the pair is not touching).
struct NeighbourList {
  std::vector<std::int32_t> start;
  std::vector<std::int32_t> j;
  std::vector<std::uint8_t> shift;
  std::vector<V3> spring;
};

/// Settle monitor (DESIGN §2); part of the checkpointed state.
struct SettleMonitor {
  std::int64_t keBelowSince = -1;       ///< first step of the current run of low-KE checks
  std::int64_t snapshotStep = -1;       ///< step of the structural snapshot (-1: none)
  std::vector<V3> snapshot;             ///< positions by index at snapshotStep
  std::int64_t snapshotContacts = 0;
  std::uint64_t snapshotHash = 0;
  double windowMaxKe = 0.0;             ///< largest KE per particle seen in the window
  /// Mobile particles that were rattlers at the last structural check (empty before it): the
  /// kinetic criterion averages over the others.
  std::vector<char> rattler;
};

struct Simulation::State {
  SceneSpec spec;

  // geometry
  std::array<bool, 3> periodic{false, false, false};
  std::array<double, 3> length{0.0, 0.0, 0.0};
  bool baseWall = true;
  double baseZ = 0.0;
  bool cylinderWall = false;
  double cylinderRadius = 0.0;
  double roughBaseTop = 0.0;
  std::array<V3, 27> shiftTable{};

  // particles by internal index: mobile [0, nMobile), frozen [nMobile, nTotal)
  std::size_t nMobile = 0;
  std::size_t nTotal = 0;
  std::vector<V3> pos, vel, spin, force, torque;
  std::vector<double> radius, mass, invMass, invInertia;
  std::vector<std::int64_t> tag;    ///< id of the particle at an index
  std::vector<std::int32_t> index;  ///< index of the particle with an id

  // neighbours
  NeighbourList list;
  std::vector<V3> referencePos;  ///< positions at the last build
  double maxRadius = 0.5;
  std::vector<std::int32_t> chunk;  ///< per-thread mobile row ranges, balanced by pair cost

  // wall springs, per mobile particle
  std::vector<V3> baseSpring, cylinderSpring;

  // per-thread scratch (not state: rebuilt on demand)
  std::vector<std::vector<V3>> threadForce, threadTorque;

  // counters
  std::int64_t step = 0;
  double time = 0.0;
  std::int64_t builds = 0;
  Random rng{1};
  SettleMonitor settle;
  double energyBound = 0.0;
  RunEnd end = RunEnd::Running;

  // diagnostics of force evaluations since the last check
  double maxOverlap = 0.0;
  std::int64_t maxOverlapI = -1, maxOverlapJ = -1;
  double maxCoulombRatio = 0.0;
  double lastStepMaxOverlap = 0.0;

  // timing (not bitwise state)
  double wallSeconds = 0.0;
  std::int64_t timedSteps = 0;

  /// What one thread saw in a force evaluation (merged by mergeDiagnostics).
  struct alignas(64) ForceDiagnostics {  // one cache line each: no false sharing
    double maxOverlap = 0.0;
    std::int64_t i = -1, j = -1;  ///< indices of the largest overlap (j = -1: a wall)
    double maxCoulomb = 0.0;
  };
  std::vector<ForceDiagnostics> threadDiagnostics;  ///< per thread: its pairs
  std::vector<ForceDiagnostics> wallDiagnostics;    ///< per thread: its particles' walls
  /// Per thread: the blocks of kTouchBlock indices its pairs write (a list, and a flag per
  /// block): its buffer is cleared and reduced there only. Blocks, not one range: across a
  /// periodic wrap a thread's rows write at both ends of the index range.
  static constexpr std::size_t kTouchBlock = 64;
  std::vector<std::vector<std::int32_t>> touchBlocks;
  std::vector<std::vector<std::uint8_t>> touchMask;
  std::vector<double> threadDisplacement;      ///< per thread: largest squared drift

  /// The split of the mobile particles among the threads for the per-particle phases (kick +
  /// drift, reduction + walls + closing kick): [particleSplit[t], particleSplit[t+1]) is
  /// thread t's, shares following each thread's measured speed (the vCPUs of a shared machine
  /// are not equally fast). Unlike the pair rows (chunk), this split changes no result: each
  /// particle's arithmetic is the same whoever does it. Not state: never checkpointed.
  std::vector<std::size_t> particleSplit;
  std::vector<double> particleSeconds;  ///< per thread: its per-particle phases, this step
  std::vector<double> particleRate;     ///< per thread: smoothed seconds per particle
  /// Moves the particle split toward equal time per thread (called between steps).
  void rebalanceParticles();
  /// Per thread: the largest squared drift from referencePos that the next step's kick + drift
  /// will give (computed by the closing kick), so the rebuild test is known before that step.
  std::vector<double> threadPrediction;

  /// The fused step's plan for one thread (computeFusedSchedule). The thread owns the mobile
  /// particles of its rows, chunk[t] to chunk[t+1]. Its rows go in blocks; before block k, its
  /// particles below driftEnd[k] are kicked and drifted (every own partner the block reads);
  /// after it, those below finishEnd[k] are finished (reduction, walls, closing kick), except
  /// the deferred ones: the particles other threads' rows use as well (`early`: drifted before
  /// any thread sweeps) and those a row far ahead still uses (the periodic wrap), finished
  /// once every thread has swept. A pair's forces on a particle the thread does not own (or on
  /// a frozen one) go into the thread's buffer, over touchBlocks (cleared before the sweep).
  struct FusedSchedule {
    std::vector<std::int32_t> blockRow, driftEnd, finishEnd;
    std::vector<std::int32_t> early, deferred;  ///< own particles, sorted
    std::vector<std::int32_t> touchBlocks;      ///< blocks of kTouchBlock indices it writes to
    std::vector<std::uint8_t> touchMask;        ///< per block: in touchBlocks
  };
  static constexpr std::uint8_t kFusedEarly = 1;     ///< another thread's rows use it
  static constexpr std::uint8_t kFusedDeferred = 2;  ///< finished after every thread swept
  static constexpr std::int32_t kFusedBlockRows = 256;
  std::vector<FusedSchedule> fusedSchedule;  ///< per thread
  std::vector<std::uint8_t> fusedFlag;       ///< per mobile particle
  bool fusedReady = false;                   ///< the plan matches the list (else: phased steps)
  std::int64_t fusedStepCount = 0;           ///< steps run fused (a metric, not state)
  /// Thread t's buffer in a fused step (threads > 1): the phased step's buffers of threads
  /// 1..T-1 serve threads 1..T-1, and one more serves thread 0.
  V3* fusedForceBuffer(std::size_t t) { return threadForce[t == 0 ? threadForce.size() - 1 : t - 1].data(); }
  V3* fusedTorqueBuffer(std::size_t t) { return threadTorque[t == 0 ? threadTorque.size() - 1 : t - 1].data(); }
  /// The plan from the list and the thread chunks (after every build and restore).
  void computeFusedSchedule();

  /// The force kernels (chosen once per run by law, friction and damping): phase 1 (pairs
  /// into the thread's buffer) and phase 2 (reduction, walls, gravity), each for thread t.
  using PhaseFn = void (*)(State&, int t);
  using ContactFn = void (*)(const State&, std::vector<schema::Contact>&);
  /// a step (springs advance; the mobile forces were cleared by kickDrift) and its phase 2
  /// with the closing half kick
  PhaseFn pairPhase = nullptr, finishKickPhase = nullptr;
  /// a step without a list rebuild, fused (see FusedSchedule), in three parts with barriers
  /// between them: the early particles kicked and drifted; the sweep; the deferred finished
  PhaseFn fusedEarly = nullptr, fusedSweep = nullptr, fusedLate = nullptr;
  PhaseFn setupPairPhase = nullptr, setupFinishPhase = nullptr;  ///< springs only read
  ContactFn collectContacts = nullptr;
  bool kernelFriction = false, kernelDamped = false;  ///< what selectKernels chose

  int threadCount() const { return std::max(1, spec.threads); }
  /// The mobile particles integrated (and reduced) by thread t.
  std::pair<std::size_t, std::size_t> mobileRange(int t) const {
    const auto tt = static_cast<std::size_t>(t);
    return {particleSplit[tt], particleSplit[tt + 1]};  // sized by ensureThreadScratch
  }
  /// Sizes the per-thread scratch (outside the step loop).
  void ensureThreadScratch();
  /// touchBlocks/touchMask from the list and the thread chunks.
  void computeTouchBlocks();
  /// The setup force evaluation (springs only read) by the calling thread, phases run for
  /// every t in turn (the same arithmetic as the parallel step, so results do not depend on
  /// who runs it).
  void evaluateForces();
  /// Folds the threads' diagnostics into maxOverlap, maxCoulombRatio, lastStepMaxOverlap.
  void mergeDiagnostics();
  /// Runs up to `count` steps (fewer if the run ends); with `monitor` the settle criteria are
  /// checked after each step. Threads > 1: one parallel region for all the steps.
  void advanceSteps(std::int64_t count, bool monitor);

  // helpers
  void selectKernels();
  void setupGeometry();
  void allocate(std::size_t n);
  void buildNeighbours();
  void wrapPositions();
  V3 minimumImage(V3 d) const;
  /// Velocity Verlet, first half kick and drift of mobile particles [lo, hi); returns the
  /// largest squared displacement since the last list build.
  double kickDrift(std::size_t lo, std::size_t hi);
  /// Step bookkeeping after the forces: counters, invariant checks, the settle monitor.
  void endStep(bool monitor);
  double kineticEnergy() const;
  /// Mean kinetic energy per mobile particle [m g d] for the settle criteria: once the pile is
  /// nearly still (below structural_ke_ratio) and at most 20 % of it are rattlers, the rattlers
  /// of the last structural check are left out (a caged particle may rock for ever).
  double settleKineticEnergy() const;
  double elasticEnergy() const;
  double gravitationalEnergy() const;
  void checkInvariants();
  void updateSettle();
  /// The structural settle signature: count and order-independent hash of the contacts among
  /// load-bearing particles; `rattler` marks the mobile particles left out (< 3 contacts,
  /// iterated).
  void contactSignature(std::int64_t& count, std::uint64_t& hash, std::vector<char>& rattler) const;
  void resetEnergyBound();
  /// The largest squared drift from referencePos that kickDrift would give now (a pass; the
  /// steps compute it as they go).
  double predictedDrift() const;
};

}  // namespace granular::engine
