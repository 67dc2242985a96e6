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

/// Settle monitor (the kinetic and structural criteria of Simulation::run); part of the
/// checkpointed state.
struct SettleMonitor {
  std::int64_t keBelowSince = -1;  ///< first step of the current run of low-KE checks
  std::int64_t peBelowSince = -1;  ///< ... of checks with KE below pe_ratio of the PE
  std::int64_t snapshotStep = -1;  ///< step of the structural snapshot (-1: none)
  std::vector<V3> snapshot;        ///< positions by index at snapshotStep
  std::int64_t snapshotContacts = 0;
  std::uint64_t snapshotHash = 0;
  double windowMaxKe = 0.0;  ///< largest KE per particle seen in the window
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
  /// Per-thread mobile row ranges: thread t sweeps rows, and owns the particles, chunk[t] to
  /// chunk[t+1]. Split by the rows' cost, then by each thread's measured speed (rebalanceRows):
  /// no result depends on it (see SharedEntry).
  std::vector<std::int32_t> chunk;
  std::vector<double> rowCostPrefix;  ///< cumulative cost of the mobile rows (from the build)

  // wall springs, per mobile particle
  std::vector<V3> baseSpring, cylinderSpring;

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
  std::vector<double> threadDisplacement;           ///< per thread: largest squared drift
  /// One contribution to a shared particle's force (one more than one thread's rows use), in
  /// a thread's log: a pair's force on partner i (pair: subtract f, and r x lever from the
  /// torque) or the sum of i's own row (add f and t). The first thread whose rows use i sums
  /// its own contributions in the main arrays as it goes; after the sweeps the later threads'
  /// logs are folded onto them in thread order: all in row order, as on one thread, so no
  /// result depends on the thread count or the split.
  struct SharedEntry {
    std::int32_t i;
    std::int32_t pair;
    V3 f, t;
    double r;
  };
  /// this step's, per writing thread u and finishing thread f: sharedLog[u * T + f]
  std::vector<std::vector<SharedEntry>> sharedLog;
  struct alignas(64) ThreadClock {
    double seconds = 0.0;  ///< in its fused steps' work since the last rebalance (no waits)
    double speed = 0.0;    ///< smoothed row cost per second
  };
  std::vector<ThreadClock> threadClock;
  std::int64_t stepsSinceRebalance = 0;
  /// Moves the chunk boundaries toward equal time per thread (between steps; every
  /// kRebalanceSteps fused steps, when the threads' times differ by more than 2 %).
  void rebalanceRows();
  static constexpr std::int64_t kRebalanceSteps = 64;
  /// The chunks from rowCostPrefix, thread t taking a share[t] of the cost.
  void splitRows(const std::vector<double>& share);
  /// rowCostPrefix from the list and the positions: a row, each pair (the sweep) and each
  /// touching pair once more (gather, contact law, write-back).
  void rebuildRowCosts();
  bool sweepDrifts = true;  ///< the sweep kicks and drifts (false: a phased step did already)

  /// Per thread: the largest squared drift from referencePos that the next step's kick + drift
  /// will give (computed by the closing kick), so the rebuild test is known before that step.
  std::vector<double> threadPrediction;
  /// The largest of them after the last step, valid while predictionStep == step (a list
  /// build, a force evaluation or a changed velocity invalidates it: -1).
  double prediction = 0.0;
  std::int64_t predictionStep = -1;

  /// The fused step's plan for one thread (computeFusedSchedule). The thread owns the mobile
  /// particles of its rows, chunk[t] to chunk[t+1]. Its rows go in blocks; before block k, its
  /// particles below driftEnd[k] are kicked and drifted (every own partner the block reads);
  /// after it, those below finishEnd[k] are finished (reduction, walls, closing kick), except
  /// the deferred ones: the shared particles, which other threads' rows use as well (`early`:
  /// drifted before any thread sweeps; their pair forces go to the logs, see SharedEntry),
  /// and those a row far ahead still uses (the periodic wrap), finished once every thread has
  /// swept. The sweep is a step's work of one thread, so these are the only hand-overs.
  struct FusedSchedule {
    std::vector<std::int32_t> blockRow, driftEnd, finishEnd;
    std::vector<std::int32_t> early, deferred;  ///< own particles, sorted (early ⊂ deferred)
    /// its share of every thread's early particles (kicked in part 1) and of the deferred ones
    /// (folded and finished in part 3): any thread may do them (the same arithmetic), so they
    /// are dealt out evenly, and no thread waits for another at those barriers
    std::vector<std::int32_t> kicks, finishes;
  };
  static constexpr std::uint8_t kFusedEarly = 1;     ///< shared: another thread's rows use it
  static constexpr std::uint8_t kFusedDeferred = 2;  ///< finished after every thread swept
  static constexpr std::int32_t kFusedBlockRows = 256;
  std::vector<FusedSchedule> fusedSchedule;  ///< per thread
  std::vector<std::uint8_t> fusedFlag;       ///< per mobile particle
  std::vector<std::int32_t> firstUser;       ///< per mobile particle: the first thread using it
  std::vector<std::int32_t> finisher;        ///< per deferred particle: who finishes it
  std::int64_t fusedStepCount = 0;           ///< steps run fused (a metric, not state)
  /// The plan from the list and the thread chunks (after every build, restore and rebalance;
  /// the list has no frozen rows).
  void computeFusedSchedule();

  /// The force kernels (chosen once per run by law, friction and damping). On one thread (and
  /// for the setup evaluation on any): phase 1 (pairs) and phase 2 (walls, gravity, kick).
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
  /// The mobile particles thread t owns (kicks, drifts and finishes).
  std::pair<std::size_t, std::size_t> mobileRange(int t) const {
    const auto tt = static_cast<std::size_t>(t);
    return {static_cast<std::size_t>(chunk[tt]), static_cast<std::size_t>(chunk[tt + 1])};
  }
  /// Sizes the per-thread scratch (outside the step loop).
  void ensureThreadScratch();
  /// The setup force evaluation (springs only read) by the calling thread, as on one thread.
  void evaluateForces();
  /// Folds the threads' diagnostics into maxOverlap, maxCoulombRatio, lastStepMaxOverlap.
  void mergeDiagnostics();
  /// Runs up to `count` steps (fewer if the run ends); with `monitor` the settle criteria are
  /// checked after each step. Threads > 1: one parallel region for all the steps.
  void advanceSteps(std::int64_t count, bool monitor);
  /// advanceSteps on one thread, and on a team of threads > 1: from the predicted drift of
  /// the first step (`predicted`), returns that of the step after the last; `trigger`: the
  /// squared drift that rebuilds the list.
  double advanceOnOneThread(std::int64_t count, bool monitor, double trigger, double predicted);
  double advanceOnTeam(std::int64_t count, bool monitor, double trigger, double predicted);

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
  /// a + s b, rounded once: written out, so that every translation unit that kicks or drifts
  /// gets the same bits (the compiler's own contraction of a += s * b may differ between
  /// call sites, and the phased and fused steps must agree to the bit)
  static V3 fusedMultiplyAdd(double s, const V3& b, const V3& a) {
    return {std::fma(s, b.x, a.x), std::fma(s, b.y, a.y), std::fma(s, b.z, a.z)};
  }
  /// One particle's opening half kick and drift, its force (and torque) cleared for the pair
  /// phase: the one arithmetic of every kick + drift (phased and fused steps alike).
  template <bool Rotate>
  void kickDriftParticle(std::size_t i, double dt, double half) {
    vel[i] = fusedMultiplyAdd(half * invMass[i], force[i], vel[i]);
    pos[i] = fusedMultiplyAdd(dt, vel[i], pos[i]);
    force[i] = V3{};
    if constexpr (Rotate) {
      spin[i] = fusedMultiplyAdd(half * invInertia[i], torque[i], spin[i]);
      torque[i] = V3{};
    }
  }
  /// The squared drift from referencePos that particle i's next kick + drift will give (its
  /// arithmetic, without the writes): the rebuild test ahead of the step.
  double nextDrift2(std::size_t i, double dt, double half) const {
    const V3 next = fusedMultiplyAdd(half * invMass[i], force[i], vel[i]);
    const V3 drift = fusedMultiplyAdd(dt, next, pos[i]) - referencePos[i];
    return dot(drift, drift);
  }
  /// Step bookkeeping after the forces: counters, invariant checks, the settle monitor.
  void endStep(bool monitor);
  double kineticEnergy() const;
  /// Mean kinetic energy per mobile particle [m g d] for the settle criteria: once the pile is
  /// nearly still (below structural_ke_ratio) and at most 20 % of it are rattlers, the rattlers
  /// of the last structural check are left out (a caged particle may rock for ever).
  /// `landed` is hasLanded() at this step.
  double settleKineticEnergy(bool landed) const;
  /// True once the pile has landed: the last structural check has run and found at most 20 %
  /// of the mobile particles rattlers. A column still falling (its particles start at rest) is
  /// never declared settled by the kinetic criterion, whatever the time step.
  bool hasLanded() const;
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
