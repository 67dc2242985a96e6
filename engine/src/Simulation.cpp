// Simulation lifecycle, velocity Verlet (translation and rotation, as LAMMPS fix nve/sphere),
// invariant checks and the settle monitor (kinetic and structural criteria).

#include "granular/engine/Simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <sstream>

#include "State.hpp"
#include "StepBarrier.hpp"
#include "granular/engine/Errors.hpp"

namespace granular::engine {

const char* runEndName(RunEnd end) {
  // indexed by the enumerator's value, in declaration order
  static constexpr const char* kNames[] = {"running",    "kinetic",   "structural", "energy",
                                           "time_limit", "cancelled", "step_limit"};
  static_assert(
      sizeof(kNames) / sizeof(kNames[0]) == static_cast<std::size_t>(RunEnd::StepLimit) + 1,
      "one name per RunEnd");
  const auto k = static_cast<std::size_t>(end);
  return k < sizeof(kNames) / sizeof(kNames[0]) ? kNames[k] : "?";
}

void Simulation::State::setupGeometry() {
  const bool cylinder = spec.scene == SceneKind::Cylinder;
  periodic = {!cylinder, !cylinder, spec.periodicZ};
  length = {cylinder ? 0.0 : spec.lx, cylinder ? 0.0 : spec.ly, spec.periodicZ ? spec.lz : 0.0};
  baseWall = spec.baseWall && !spec.periodicZ;
  baseZ = 0.0;
  cylinderWall = cylinder;
  cylinderRadius = 0.5 * spec.cylinderDiameter;
  for (int sz = -1; sz <= 1; ++sz)
    for (int sy = -1; sy <= 1; ++sy)
      for (int sx = -1; sx <= 1; ++sx) {
        shiftTable[static_cast<std::size_t>((sx + 1) + 3 * (sy + 1) + 9 * (sz + 1))] = {
            sx * length[0], sy * length[1], sz * length[2]};
      }
  selectKernels();
}

void Simulation::State::allocate(std::size_t n) {
  nTotal = n;
  pos.assign(n, {});
  vel.assign(n, {});
  spin.assign(n, {});
  force.assign(n, {});
  torque.assign(n, {});
  radius.assign(n, 0.5);
  mass.assign(n, 1.0);
  invMass.assign(n, 1.0);
  invInertia.assign(n, 0.0);
  tag.assign(n, 0);
  index.assign(n, 0);
  baseSpring.assign(nMobile, {});
  cylinderSpring.assign(nMobile, {});
}

Simulation::Simulation(std::unique_ptr<State> state) : m_state(std::move(state)) {}
Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;
Simulation::~Simulation() = default;

Simulation::Simulation(const SceneSpec& spec, const std::vector<ParticleState>& mobile,
                       const std::vector<ParticleState>& frozen)
    : m_state(std::make_unique<State>()) {
  validateScene(spec);
  State& s = *m_state;
  s.spec = spec;
  s.rng.reseed(spec.seed);
  s.nMobile = mobile.size();
  s.allocate(mobile.size() + frozen.size());
  s.setupGeometry();
  double top = 0.0;
  for (std::size_t i = 0; i < s.nTotal; ++i) {
    const bool isFrozen = i >= s.nMobile;
    const ParticleState& p = isFrozen ? frozen[i - s.nMobile] : mobile[i];
    s.pos[i] = p.position;
    s.vel[i] = isFrozen ? V3{} : p.velocity;
    s.spin[i] = isFrozen ? V3{} : p.spin;
    s.radius[i] = p.radius;
    s.mass[i] = p.mass;
    // frozen particles act as walls: infinite mass, so m_eff = m of the mobile partner
    s.invMass[i] = isFrozen ? 0.0 : 1.0 / p.mass;
    s.invInertia[i] = isFrozen ? 0.0 : 1.0 / (0.4 * p.mass * p.radius * p.radius);
    s.tag[i] = static_cast<std::int64_t>(i);
    s.index[i] = static_cast<std::int32_t>(i);
    s.maxRadius = std::max(s.maxRadius, p.radius);
    if (isFrozen) top = std::max(top, p.position.z + p.radius);
  }
  s.roughBaseTop = top;
  s.buildNeighbours();
  // initial forces without advancing springs (as a run's setup does)
  s.evaluateForces();
  s.maxOverlap = 0.0;
  s.maxCoulombRatio = 0.0;
  s.resetEnergyBound();
}

void Simulation::State::resetEnergyBound() {
  // a dissipative system never gains energy: kinetic energy above twice the initial total
  // (kinetic + gravitational above the lowest particle + elastic) is a blow-up
  double lowest = 0.0;
  if (nMobile > 0) {
    lowest = pos[0].z;
    for (std::size_t i = 0; i < nMobile; ++i) lowest = std::min(lowest, pos[i].z);
  }
  double gravitational = 0.0;
  for (std::size_t i = 0; i < nMobile; ++i) {
    gravitational += mass[i] * spec.gravity * (pos[i].z - std::min(lowest, baseZ));
  }
  energyBound = 2.0 * (kineticEnergy() + gravitational + elasticEnergy()) +
                1e-6 * static_cast<double>(std::max<std::size_t>(nMobile, 1));
}

double Simulation::State::kickDrift(std::size_t lo, std::size_t hi) {
  const double dt = spec.dt, half = 0.5 * spec.dt;
  const bool rotate = spec.mu > 0.0;
  double m2 = 0.0;
  for (std::size_t i = lo; i < hi; ++i) {
    if (rotate) {
      kickDriftParticle<true>(i, dt, half);
    } else {
      kickDriftParticle<false>(i, dt, half);
    }
    const V3 d = pos[i] - referencePos[i];
    m2 = std::max(m2, dot(d, d));
  }
  return m2;
}

void Simulation::State::ensureThreadScratch() {
  const auto nt = static_cast<std::size_t>(threadCount());
  threadDiagnostics.resize(nt);
  wallDiagnostics.resize(nt);
  threadDisplacement.resize(nt);
  threadPrediction.resize(nt);
  sharedLog.resize(nt * nt);
  threadClock.resize(nt);
}

void Simulation::State::evaluateForces() {
  predictionStep = -1;
  setupPairPhase(*this, 0);
  setupFinishPhase(*this, 0);
  mergeDiagnostics();
}

void Simulation::State::mergeDiagnostics() {
  // the largest overlap of the step; in a tie the smaller (i, j) (j = -1: a wall), so that the
  // particles named do not depend on which thread saw which contact
  ForceDiagnostics best;
  auto fold = [&](ForceDiagnostics& d) {
    if (d.maxOverlap > best.maxOverlap ||
        (d.maxOverlap == best.maxOverlap && d.i >= 0 &&
         (best.i < 0 || d.i < best.i || (d.i == best.i && d.j < best.j)))) {
      best.maxOverlap = d.maxOverlap;
      best.i = d.i;
      best.j = d.j;
    }
    maxCoulombRatio = std::max(maxCoulombRatio, d.maxCoulomb);
    d = ForceDiagnostics{};
  };
  for (ForceDiagnostics& d : threadDiagnostics) fold(d);
  for (ForceDiagnostics& d : wallDiagnostics) fold(d);
  if (best.maxOverlap > maxOverlap) {
    maxOverlap = best.maxOverlap;
    maxOverlapI = best.i >= 0 ? tag[static_cast<std::size_t>(best.i)] : -1;
    maxOverlapJ = best.j >= 0 ? tag[static_cast<std::size_t>(best.j)] : -1;
  }
  lastStepMaxOverlap = best.maxOverlap;
}

double Simulation::State::kineticEnergy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < nMobile; ++i) {
    e += 0.5 * mass[i] * dot(vel[i], vel[i]);
    if (invInertia[i] > 0.0) e += 0.5 / invInertia[i] * dot(spin[i], spin[i]);
  }
  return e;
}

bool Simulation::State::hasLanded() const {
  if (settle.rattler.size() < nMobile || nMobile == 0) return false;
  const auto rattlers = static_cast<std::size_t>(
      std::count(settle.rattler.begin(), settle.rattler.begin() + nMobile, char{1}));
  return static_cast<double>(rattlers) <= 0.2 * static_cast<double>(nMobile) && rattlers < nMobile;
}

double Simulation::State::settleKineticEnergy(bool landed) const {
  double all = 0.0, loadBearing = 0.0;
  std::size_t rattlers = 0;
  for (std::size_t i = 0; i < nMobile; ++i) {
    double e = 0.5 * mass[i] * dot(vel[i], vel[i]);
    if (invInertia[i] > 0.0) e += 0.5 / invInertia[i] * dot(spin[i], spin[i]);
    all += e;
    if (landed && settle.rattler[i]) {
      ++rattlers;
    } else {
      loadBearing += e;
    }
  }
  const double n = static_cast<double>(std::max<std::size_t>(nMobile, 1));
  const double weight = spec.gravity > 0.0 ? spec.gravity : 1.0;  // m g d with m = d = 1
  all /= n * weight;
  // leave the rattlers out only once the whole pile is nearly still and has landed (a falling
  // column is all "rattlers", and must not be declared settled by its bottom layer)
  if (rattlers == 0 || all >= spec.settle.structuralKeRatio) return all;
  return loadBearing / ((n - static_cast<double>(rattlers)) * weight);
}

double Simulation::State::gravitationalEnergy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < nMobile; ++i) e += mass[i] * spec.gravity * (pos[i].z - baseZ);
  return e;
}

void Simulation::State::checkInvariants() {
  for (std::size_t i = 0; i < nMobile; ++i) {
    const double sum = pos[i].x + pos[i].y + pos[i].z + vel[i].x + vel[i].y + vel[i].z + spin[i].x +
                       spin[i].y + spin[i].z;
    if (!std::isfinite(sum)) {
      std::ostringstream msg;
      msg << "non-finite state of particle " << tag[i] << " at step " << step
          << " (position or velocity is NaN/Inf): the time step is too large or the input is bad";
      throw SimulationError(step, tag[i], msg.str());
    }
  }
  if (maxOverlap > spec.overlapBound) {
    std::ostringstream msg;
    msg << "overlap " << maxOverlap << " d between particle " << maxOverlapI << " and "
        << (maxOverlapJ >= 0 ? "particle " + std::to_string(maxOverlapJ) : std::string("a wall"))
        << " by step " << step << " exceeds the bound " << spec.overlapBound
        << " d: the springs are too soft for the load or dt is too large";
    throw SimulationError(step, maxOverlapI, msg.str());
  }
  const double ke = kineticEnergy();
  if (!(ke <= energyBound)) {
    std::ostringstream msg;
    msg << "kinetic energy " << ke << " m g d at step " << step << " exceeds twice the initial "
        << "total energy (bound " << energyBound << "): the integration is unstable";
    throw SimulationError(step, -1, msg.str());
  }
  maxOverlap = 0.0;
}

void Simulation::State::contactSignature(std::int64_t& count, std::uint64_t& hash,
                                         std::vector<char>& rattler) const {
  // the touching pairs once, then the rattlers: mobile particles with fewer than 3 contacts,
  // removed until none is left (a caged particle rocking on its tangential springs, which
  // gamma_t = 0 leaves undamped, never changes the load-bearing structure)
  std::vector<std::pair<std::int32_t, std::int32_t>> touching;
  for (std::size_t i = 0; i < nTotal; ++i) {
    for (std::int32_t k = list.start[i]; k < list.start[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(list.j[static_cast<std::size_t>(k)]);
      const V3 d = pos[i] - pos[j] + shiftTable[list.shift[static_cast<std::size_t>(k)]];
      const double rs = radius[i] + radius[j];
      if (dot(d, d) >= rs * rs) continue;
      touching.emplace_back(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
    }
  }
  std::vector<int> contacts(nTotal, 0);
  std::vector<char> wall(nMobile, 0);
  for (const auto& [i, j] : touching) {
    ++contacts[static_cast<std::size_t>(i)];
    ++contacts[static_cast<std::size_t>(j)];
  }
  for (std::size_t i = 0; i < nMobile; ++i) {
    const bool onBase = baseWall && pos[i].z - baseZ < radius[i];
    const bool onCylinder =
        cylinderWall &&
        std::sqrt(pos[i].x * pos[i].x + pos[i].y * pos[i].y) + radius[i] > cylinderRadius;
    wall[i] = static_cast<char>(onBase) | static_cast<char>(onCylinder ? 2 : 0);
    contacts[i] += (onBase ? 1 : 0) + (onCylinder ? 1 : 0);
  }
  rattler.assign(nTotal, 0);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t i = 0; i < nMobile; ++i) {
      if (!rattler[i] && contacts[i] < 3) {
        rattler[i] = 1;
        changed = true;
      }
    }
    if (!changed) break;
    std::fill(contacts.begin(), contacts.end(), 0);
    for (const auto& [i, j] : touching) {
      if (rattler[static_cast<std::size_t>(i)] || rattler[static_cast<std::size_t>(j)]) continue;
      ++contacts[static_cast<std::size_t>(i)];
      ++contacts[static_cast<std::size_t>(j)];
    }
    for (std::size_t i = 0; i < nMobile; ++i) contacts[i] += (wall[i] & 1) + ((wall[i] >> 1) & 1);
  }
  count = 0;
  hash = 0;
  for (const auto& [ii, jj] : touching) {
    const auto i = static_cast<std::size_t>(ii), j = static_cast<std::size_t>(jj);
    if (rattler[i] || rattler[j]) continue;
    ++count;
    const auto a = static_cast<std::uint64_t>(std::min(tag[i], tag[j]));
    const auto b = static_cast<std::uint64_t>(std::max(tag[i], tag[j]));
    std::uint64_t h = a * 0x9e3779b97f4a7c15ULL ^ (b + 0x632be59bd9b4e019ULL + (a << 6));
    h ^= h >> 31;
    h *= 0xbf58476d1ce4e5b9ULL;
    h ^= h >> 29;
    hash ^= h;  // order-independent
  }
  for (std::size_t i = 0; i < nMobile; ++i) {
    if (rattler[i]) continue;
    if (wall[i] & 1) {
      ++count;
      hash ^= 0xa0761d6478bd642fULL * static_cast<std::uint64_t>(tag[i] + 1);
    }
    if (wall[i] & 2) {
      ++count;
      hash ^= 0xe7037ed1a0b428dbULL * static_cast<std::uint64_t>(tag[i] + 1);
    }
  }
}

namespace {

/// One check of a criterion that must hold for `hold` steps: `since` is the step at which the
/// current run of checks that held began (-1: the last check failed). True once it has lasted.
bool heldFor(bool holds, std::int64_t step, std::int64_t hold, std::int64_t& since) {
  if (!holds) {
    since = -1;
    return false;
  }
  if (since < 0) since = step;
  return step - since >= hold;
}

}  // namespace

void Simulation::State::updateSettle() {
  const SettleSpec& rule = spec.settle;
  const std::int64_t keEvery = std::clamp<std::int64_t>(rule.holdSteps / 10, 1, 100);
  if (step % keEvery == 0) {
    const bool landed = hasLanded();  // one pass over the rattler marks per check
    const double ke = settleKineticEnergy(landed);
    settle.windowMaxKe = std::max(settle.windowMaxKe, ke);
    if (heldFor(ke < rule.keRatio && landed, step, rule.holdSteps, settle.keBelowSince)) {
      end = RunEnd::SettledKinetic;
      return;
    }
    // the energy criterion: all of the kinetic energy (rattlers included) against the
    // potential energy above the base
    const bool belowPe = landed && kineticEnergy() < rule.peRatio * gravitationalEnergy();
    if (heldFor(belowPe, step, rule.peHoldSteps, settle.peBelowSince)) {
      end = RunEnd::SettledEnergy;
      return;
    }
  }
  if (step % rule.windowSteps == 0) {
    std::int64_t count = 0;
    std::uint64_t hash = 0;
    std::vector<char> rattler;
    contactSignature(count, hash, rattler);
    if (settle.snapshotStep >= 0) {
      double maxDisp2 = 0.0;  // of the load-bearing particles (rattlers may rock in place)
      for (std::size_t i = 0; i < nMobile; ++i) {
        if (rattler[i]) continue;
        const V3 d = minimumImage(pos[i] - settle.snapshot[i]);
        maxDisp2 = std::max(maxDisp2, dot(d, d));
      }
      const bool still = std::sqrt(maxDisp2) < rule.maxDisplacement;
      if (still && count == settle.snapshotContacts && hash == settle.snapshotHash &&
          settle.windowMaxKe < rule.structuralKeRatio && count > 0) {
        end = RunEnd::SettledStructural;
        return;
      }
    }
    settle.rattler = std::move(rattler);
    settle.snapshot.assign(pos.begin(), pos.begin() + static_cast<std::ptrdiff_t>(nMobile));
    settle.snapshotStep = step;
    settle.snapshotContacts = count;
    settle.snapshotHash = hash;
    settle.windowMaxKe = 0.0;
  }
  if (time >= rule.maxTime - 0.5 * spec.dt) end = RunEnd::TimeLimit;
}

void Simulation::State::endStep(bool monitor) {
  mergeDiagnostics();
  ++step;
  time = static_cast<double>(step) * spec.dt;
  if (step % spec.checkInterval == 0) checkInvariants();
  if (monitor) updateSettle();
}

double Simulation::State::predictedDrift() const {
  const double dt = spec.dt, half = 0.5 * spec.dt;
  double m2 = 0.0;
  for (std::size_t i = 0; i < nMobile; ++i) m2 = std::max(m2, nextDrift2(i, dt, half));
  return m2;
}

namespace {

/// A fused step by thread t of the team (early part, sweep, late part, with barriers between);
/// the thread's working time, not its waits, goes to its clock (rebalanceRows reads it).
void fusedStepOnThread(Simulation::State& s, int t, StepBarrier& barrier) {
  const double started = omp_get_wtime();
  s.fusedEarly(s, t);
  double worked = omp_get_wtime() - started;
  barrier.arriveAndWait();
  double resumed = omp_get_wtime();
  s.fusedSweep(s, t);
  worked += omp_get_wtime() - resumed;
  barrier.arriveAndWait();
  resumed = omp_get_wtime();
  s.fusedLate(s, t);
  s.threadClock[static_cast<std::size_t>(t)].seconds += worked + (omp_get_wtime() - resumed);
}

/// A step of thread t of the team that may rebuild: kick + drift everything, rebuild on thread
/// 0 if some particle moved more than `trigger` (the others wait at the next barrier), then the
/// same sweep without its drift. False when the rebuild threw (into `error`): every thread sees
/// that after the barrier, so all leave together.
bool phasedStepOnThread(Simulation::State& s, int t, StepBarrier& barrier, double trigger,
                        std::exception_ptr& error) {
  const auto [lo, hi] = s.mobileRange(t);
  s.threadDisplacement[static_cast<std::size_t>(t)] = s.kickDrift(lo, hi);
  barrier.arriveAndWait();
  const double moved = *std::max_element(s.threadDisplacement.begin(), s.threadDisplacement.end());
  if (t == 0) {
    try {
      if (moved > trigger) s.buildNeighbours();
    } catch (...) {
      error = std::current_exception();
    }
    s.sweepDrifts = false;
  }
  barrier.arriveAndWait();
  if (error) return false;
  s.fusedEarly(s, t);
  barrier.arriveAndWait();
  s.fusedSweep(s, t);
  barrier.arriveAndWait();
  s.fusedLate(s, t);
  return true;
}

}  // namespace

void Simulation::State::advanceSteps(std::int64_t count, bool monitor) {
  // velocity Verlet: half kick + drift, forces at the new positions, half kick
  const double trigger = 0.25 * spec.skin * spec.skin;  // some particle moved > skin/2
  // a step that will rebuild the list (known ahead: the closing kick predicts the next
  // drift) runs phase by phase; the others are fused
  const double predicted = predictionStep == step ? prediction : predictedDrift();
  // the next call starts from the last prediction (a pass less for step(1))
  prediction = threadCount() == 1 ? advanceOnOneThread(count, monitor, trigger, predicted)
                                  : advanceOnTeam(count, monitor, trigger, predicted);
  predictionStep = step;
}

double Simulation::State::advanceOnOneThread(std::int64_t count, bool monitor, double trigger,
                                             double predicted) {
  for (std::int64_t k = 0; k < count && end == RunEnd::Running; ++k) {
    if (spec.fusedSteps && predicted <= trigger) {
      fusedEarly(*this, 0);
      fusedSweep(*this, 0);
      fusedLate(*this, 0);
      ++fusedStepCount;
    } else {
      if (kickDrift(0, nMobile) > trigger) buildNeighbours();
      pairPhase(*this, 0);
      finishKickPhase(*this, 0);
    }
    predicted = threadPrediction[0];
    endStep(monitor);
  }
  return predicted;
}

double Simulation::State::advanceOnTeam(std::int64_t count, bool monitor, double trigger,
                                        double predicted) {
  // one parallel region for all the steps; the serial parts (list builds, bookkeeping) run
  // on thread 0 between barriers, and an exception there is carried out of the region. Every thread
  // reads the same `predicted` (after a barrier), so all take the same branch. Either branch
  // sweeps with the shared particles' sums logged (SharedEntry): the result is the one-thread
  // result, whatever the split, so the split may follow the threads' measured speed.
  const int nt = threadCount();
  std::exception_ptr error;
  bool stop = end != RunEnd::Running;
  StepBarrier barrier(nt);  // not OpenMP's: it sleeps soon (see StepBarrier)
  bool teamShort = false;
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    // the barrier and the row chunks are for nt threads: with fewer, none steps
    const bool team = omp_get_num_threads() == nt;
    if (!team && t == 0) teamShort = true;
    for (std::int64_t k = 0; team && k < count && !stop; ++k) {
      const bool fused = spec.fusedSteps && predicted <= trigger;
      if (fused) {
        fusedStepOnThread(*this, t, barrier);
      } else if (!phasedStepOnThread(*this, t, barrier, trigger, error)) {
        break;
      }
      barrier.arriveAndWait();
      if (t == 0) {
        sweepDrifts = true;
        try {
          endStep(monitor);
          if (fused) {
            ++fusedStepCount;
            if (++stepsSinceRebalance >= kRebalanceSteps) rebalanceRows();
          }
        } catch (...) {
          error = std::current_exception();
        }
        predicted = *std::max_element(threadPrediction.begin(), threadPrediction.end());
        stop = error != nullptr || end != RunEnd::Running;
      }
      barrier.arriveAndWait();
    }
  }
  if (teamShort) {
    throw std::runtime_error("the OpenMP runtime gave fewer than the " + std::to_string(nt) +
                             " engine threads asked for (OMP_THREAD_LIMIT?)");
  }
  sweepDrifts = true;
  if (error) std::rethrow_exception(error);
  return predicted;
}

void Simulation::step(std::int64_t steps) {
  State& s = *m_state;
  const auto t0 = std::chrono::steady_clock::now();
  s.end = RunEnd::Running;  // a run that has ended (settled, time limit) steps on when asked
  s.advanceSteps(steps, false);
  s.wallSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.timedSteps += steps;
}

RunEnd Simulation::run(const RunCallbacks& callbacks, std::int64_t maxSteps) {
  State& s = *m_state;
  const std::int64_t stepsMax =
      static_cast<std::int64_t>(std::ceil(s.spec.settle.maxTime / s.spec.dt - 1e-9));
  const std::int64_t firstStep = s.step;
  const std::int64_t progressEvery = std::max<std::int64_t>(1, callbacks.progressEvery);
  auto lastReport = std::chrono::steady_clock::now();
  std::int64_t lastReportStep = s.step;
  s.end = RunEnd::Running;
  while (s.end == RunEnd::Running) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::int64_t stepBefore = s.step;
    // advance to the next event (progress or checkpoint boundary), one step at a time
    std::int64_t next = (s.step / progressEvery + 1) * progressEvery;
    if (callbacks.checkpointEvery > 0) {
      next = std::min(next, (s.step / callbacks.checkpointEvery + 1) * callbacks.checkpointEvery);
    }
    if (maxSteps > 0) next = std::min(next, firstStep + maxSteps);
    s.advanceSteps(next - s.step, true);
    const auto t1 = std::chrono::steady_clock::now();
    s.wallSeconds += std::chrono::duration<double>(t1 - t0).count();
    s.timedSteps += s.step - stepBefore;
    if (s.end == RunEnd::Running && maxSteps > 0 && s.step >= firstStep + maxSteps) {
      s.end = RunEnd::StepLimit;
    }
    if (callbacks.checkpoint && callbacks.checkpointEvery > 0 &&
        s.step % callbacks.checkpointEvery == 0 && s.end == RunEnd::Running) {
      callbacks.checkpoint(s.step);
    }
    if (s.step % progressEvery == 0 || s.end != RunEnd::Running) {
      const double seconds = std::chrono::duration<double>(t1 - lastReport).count();
      Progress p;
      p.step = s.step;
      p.stepsMax = stepsMax;
      p.time = s.time;
      p.kineticPerParticle =
          s.kineticEnergy() / static_cast<double>(std::max<std::size_t>(s.nMobile, 1));
      p.particleStepsPerSecond = seconds > 0.0
                                     ? static_cast<double>(s.nMobile) *
                                           static_cast<double>(s.step - lastReportStep) / seconds
                                     : 0.0;
      p.maxOverlap = s.lastStepMaxOverlap;
      if (callbacks.progress) callbacks.progress(p);
      lastReport = t1;
      lastReportStep = s.step;
      if (callbacks.cancelled && s.end == RunEnd::Running && callbacks.cancelled()) {
        s.end = RunEnd::Cancelled;
      }
    }
  }
  return s.end;
}

void Simulation::rebuildNeighbours() { m_state->buildNeighbours(); }
void Simulation::evaluateForces() { m_state->evaluateForces(); }

schema::Packing Simulation::packing() const {
  const State& s = *m_state;
  schema::Packing p;
  p.cell.scene = s.spec.scene;
  p.cell.lx = s.periodic[0] ? s.length[0] : 0.0;
  p.cell.ly = s.periodic[1] ? s.length[1] : 0.0;
  p.cell.cylinderDiameter = s.cylinderWall ? s.spec.cylinderDiameter : 0.0;
  p.cell.baseZ = s.baseZ;
  p.cell.roughBaseTop = s.roughBaseTop;
  p.gravity = s.spec.gravity;
  p.friction = s.spec.mu;
  p.particleMass = s.nMobile > 0 ? s.mass[0] : 1.0;
  p.particles.resize(s.nTotal);
  for (std::size_t id = 0; id < s.nTotal; ++id) {
    const auto i = static_cast<std::size_t>(s.index[id]);
    schema::Particle& q = p.particles[id];
    q.id = static_cast<std::int64_t>(id);
    V3 x = s.pos[i];
    if (s.periodic[0]) x.x -= s.length[0] * std::floor(x.x / s.length[0]);
    if (s.periodic[1]) x.y -= s.length[1] * std::floor(x.y / s.length[1]);
    if (s.periodic[2]) x.z -= s.length[2] * std::floor(x.z / s.length[2]);
    q.position = {x.x, x.y, x.z};
    q.velocity = {s.vel[i].x, s.vel[i].y, s.vel[i].z};
    q.spin = {s.spin[i].x, s.spin[i].y, s.spin[i].z};
    q.radius = s.radius[i];
    q.mass = s.mass[i];
    q.frozen = i >= s.nMobile;
  }
  s.collectContacts(s, p.contacts);
  schema::sortContacts(p.contacts);
  return p;
}

std::size_t Simulation::mobileCount() const { return m_state->nMobile; }
std::size_t Simulation::frozenCount() const { return m_state->nTotal - m_state->nMobile; }
V3 Simulation::position(std::int64_t id) const {
  return m_state->pos[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])];
}
V3 Simulation::velocity(std::int64_t id) const {
  return m_state->vel[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])];
}
V3 Simulation::spin(std::int64_t id) const {
  return m_state->spin[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])];
}
V3 Simulation::force(std::int64_t id) const {
  return m_state->force[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])];
}
void Simulation::setVelocity(std::int64_t id, const V3& v) {
  m_state->vel[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])] = v;
  m_state->resetEnergyBound();
  m_state->predictionStep = -1;
}
void Simulation::setSpin(std::int64_t id, const V3& w) {
  m_state->spin[static_cast<std::size_t>(m_state->index[static_cast<std::size_t>(id)])] = w;
  m_state->resetEnergyBound();
  m_state->predictionStep = -1;
}
std::int64_t Simulation::stepCount() const { return m_state->step; }
double Simulation::time() const { return m_state->time; }
double Simulation::kineticEnergy() const { return m_state->kineticEnergy(); }
double Simulation::potentialEnergy() const {
  return m_state->gravitationalEnergy() + m_state->elasticEnergy();
}
V3 Simulation::momentum() const {
  V3 p;
  for (std::size_t i = 0; i < m_state->nMobile; ++i) p += m_state->mass[i] * m_state->vel[i];
  return p;
}
double Simulation::maxOverlap() const { return m_state->lastStepMaxOverlap; }
double Simulation::maxCoulombRatio() const { return m_state->maxCoulombRatio; }
const SceneSpec& Simulation::spec() const { return m_state->spec; }

ModelDescription Simulation::model() const {
  const State& s = *m_state;
  ModelDescription m;
  m.law = s.spec.law;
  // the kernel State::selectKernels (Forces.cpp) chose, and the predicate of kickDrift/kick
  m.friction = s.kernelFriction;
  m.tangentialDamping = s.kernelDamped;
  m.rotation = s.spec.mu > 0.0;
  m.periodicX = s.periodic[0];
  m.periodicY = s.periodic[1];
  m.periodicZ = s.periodic[2];
  m.baseWall = s.baseWall;
  m.cylinderWall = s.cylinderWall;
  m.mobile = s.nMobile;
  m.frozen = s.nTotal - s.nMobile;
  m.dt = s.spec.dt;
  m.criticalTimeStep = criticalTimeStep(s.spec);
  return m;
}

RunMetrics Simulation::metrics() const {
  const State& s = *m_state;
  RunMetrics m;
  m.steps = s.step;
  m.wallSeconds = s.wallSeconds;
  m.particleStepsPerSecond =
      s.wallSeconds > 0.0
          ? static_cast<double>(s.nMobile) * static_cast<double>(s.timedSteps) / s.wallSeconds
          : 0.0;
  m.threads = s.spec.threads;
  m.end = s.end;
  m.time = s.time;
  m.neighbourBuilds = s.builds;
  m.fusedSteps = s.fusedStepCount;
  return m;
}

}  // namespace granular::engine
