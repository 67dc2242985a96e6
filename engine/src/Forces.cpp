// The pair loop, the wall contacts and the contact output; the contact law itself (paper
// Eqs. 1-2, in the fixed order normal -> damping -> tangential spring -> Coulomb cap) is
// ContactLaws.hpp's contactKernel, which every path here calls: in SIMD lanes for the pairs,
// once per contact for the walls and the output. The kernels are specialised at compile time
// by the law, friction (mu > 0) and tangential damping (gamma_t > 0) and chosen once per run.

#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <variant>

#include "State.hpp"
#include "granular/engine/ContactLaws.hpp"

namespace granular::engine {
namespace {

using Coefficients = ContactCoefficients;

Coefficients coefficientsOf(const SceneSpec& s) {
  return {s.kn, s.kt, s.gammaN, s.gammaT, s.mu, s.dt};
}

/// contactKernel's outputs for a single contact (the walls and the contact output).
struct SingleContact {
  V3 spring, normalForce, tangentialForce;
  double ratio = 0.0;
  void storeSpring(int, double x, double y, double z) { spring = {x, y, z}; }
  void storeNormalForce(int, double fnx, double fny, double fnz) {
    normalForce = {fnx, fny, fnz};
    tangentialForce = {};
    ratio = 0.0;
  }
  void storeForces(int, double, double, double, double fnx, double fny, double fnz, double tx,
                   double ty, double tz, double coulombRatio) {
    normalForce = {fnx, fny, fnz};
    tangentialForce = {tx, ty, tz};
    ratio = coulombRatio;
  }
};

/// contactKernel for one contact given as vectors (the walls and the contact output). n: unit
/// normal from j (or the wall) to i; overlap delta > 0; contactDiameter: d of f(delta/d);
/// effectiveMass m_eff; relativeVelocity v_i - v_j; rolledSpin r_i w_i + r_j w_j. With Advance
/// the spring is advanced in place; without it (output) it is only read. Returns the Coulomb
/// ratio (|F_t| / (mu |F_n|) at the cap, 0 below it).
template <class Law, bool Friction, bool Damped, bool Advance>
inline double contactForce(const Coefficients& c, const V3& n, double overlap,
                           double contactDiameter, double effectiveMass, const V3& relativeVelocity,
                           const V3& rolledSpin, V3& spring, V3& normalForce, V3& tangentialForce) {
  SingleContact out;
  contactKernel<Law, Friction, Damped, Advance>(
      c, out, 0, n.x, n.y, n.z, overlap, contactDiameter, effectiveMass, relativeVelocity.x,
      relativeVelocity.y, relativeVelocity.z, rolledSpin.x, rolledSpin.y, rolledSpin.z, spring.x,
      spring.y, spring.z);
  if constexpr (Friction && Advance) spring = out.spring;
  normalForce = out.normalForce;
  tangentialForce = out.tangentialForce;
  return out.ratio;
}

using Diagnostics = Simulation::State::ForceDiagnostics;

/// The pair loop works in batches of touching pairs, in three passes: (1) a branch-free sweep of
/// the rows finds the touching pairs (the contact test of a settled packing is a coin toss for
/// the branch predictor) and copies their inputs into columns; (2) the contact law runs over the
/// columns in SIMD lanes, every branch a select; (3) the forces, torques and springs are written
/// back in row order, so every force sum is added in the same order as a plain pair loop (the
/// result does not depend on the batch size or the thread count).
constexpr int kBatch = 64;  // a multiple of the widest SIMD width (8 doubles)

struct alignas(64) PairBatch {
  // inputs
  alignas(64) double dx[kBatch], dy[kBatch], dz[kBatch], radsum[kBatch];
  alignas(64) double vx[kBatch], vy[kBatch], vz[kBatch];  // v_i - v_j
  alignas(64) double wx[kBatch], wy[kBatch], wz[kBatch];  // r_i w_i + r_j w_j
  alignas(64) double meff[kBatch];  // holds 1/m_i + 1/m_j until pass 2 inverts it
  alignas(64) double sx[kBatch], sy[kBatch], sz[kBatch];  // spring in, advanced spring out
  // outputs: total force on i, the lever n x F_t, overlap, Coulomb ratio
  alignas(64) double fx[kBatch], fy[kBatch], fz[kBatch];
  alignas(64) double lx[kBatch], ly[kBatch], lz[kBatch];
  alignas(64) double overlap[kBatch], ratio[kBatch];
  std::int32_t row[kBatch], j[kBatch], k[kBatch];

  // contactKernel's outputs into lane m
  void storeSpring(int m, double x, double y, double z) {
    sx[m] = x;
    sy[m] = y;
    sz[m] = z;
  }
  void storeNormalForce(int m, double fnx, double fny, double fnz) {
    fx[m] = fnx;
    fy[m] = fny;
    fz[m] = fnz;
  }
  void storeForces(int m, double nx, double ny, double nz, double fnx, double fny, double fnz,
                   double tx, double ty, double tz, double coulombRatio) {
    ratio[m] = coulombRatio;
    lx[m] = ny * tz - nz * ty;
    ly[m] = nz * tx - nx * tz;
    lz[m] = nx * ty - ny * tx;
    fx[m] = fnx + tx;
    fy[m] = fny + ty;
    fz[m] = fnz + tz;
  }
};

/// Pass 2: the contact geometry and contactKernel over lanes [0, count), count a multiple of
/// 8 (padded), so no lane runs in a scalar remainder loop.
template <class Law, bool Friction, bool Damped, bool Advance>
void batchForces(PairBatch& b, const Coefficients& c, int count) {
#pragma omp simd
  for (int m = 0; m < count; ++m) {
    // geometry: the overlap and the unit normal from j to i
    const double r = std::sqrt(b.dx[m] * b.dx[m] + b.dy[m] * b.dy[m] + b.dz[m] * b.dz[m]);
    const double overlap = b.radsum[m] - r;
    const double inv = 1.0 / r;
    b.overlap[m] = overlap;
    contactKernel<Law, Friction, Damped, Advance>(
        c, b, m, inv * b.dx[m], inv * b.dy[m], inv * b.dz[m], overlap, b.radsum[m], 1.0 / b.meff[m],
        b.vx[m], b.vy[m], b.vz[m], Friction ? b.wx[m] : 0.0, Friction ? b.wy[m] : 0.0,
        Friction ? b.wz[m] : 0.0, Friction ? b.sx[m] : 0.0, Friction ? b.sy[m] : 0.0,
        Friction ? b.sz[m] : 0.0);
  }
}

/// Running sums of the row being written back (a row may span batches).
struct RowSums {
  std::int32_t row = -1;
  V3 f{}, t{};
};

/// Where a thread's pair forces go. On one thread (Split false), all into the main arrays. On
/// several, the contributions to a shared particle (fusedFlag kFusedEarly) that this thread's
/// rows do not use first go to its log (State::SharedEntry), the rest into the main arrays;
/// a frozen particle's force is never used: thread 0 keeps it in the main arrays (it clears
/// them), the others drop it.
struct Targets {
  const std::uint8_t* flag = nullptr;       ///< fusedFlag, per mobile particle
  const std::int32_t* firstUser = nullptr;  ///< per mobile particle
  std::int32_t thread = 0;
  std::int32_t nMobile = 0;
  bool frozenToMain = true;
  std::vector<Simulation::State::SharedEntry>* logs = nullptr;  ///< this thread's, by finisher
  const std::int32_t* finisher = nullptr;                       ///< per deferred particle
};

/// a -= r * l, rounded once (the same bits in the main arrays and in the log's fold)
inline void subtractScaled(V3& a, double r, const V3& l) {
  a.x = std::fma(-r, l.x, a.x);
  a.y = std::fma(-r, l.y, a.y);
  a.z = std::fma(-r, l.z, a.z);
}

/// A row's sum, at the end of the row (i's own row: its place in i's sum is here).
template <bool Friction, bool Split>
inline void addRowSum(const Targets& to, V3* force, V3* torque, const RowSums& sums) {
  if (Split && (to.flag[sums.row] & Simulation::State::kFusedEarly) &&
      to.firstUser[sums.row] != to.thread) {
    to.logs[to.finisher[sums.row]].push_back({sums.row, 0, sums.f, sums.t, 0.0});
    return;
  }
  force[sums.row] += sums.f;
  if constexpr (Friction) torque[sums.row] += sums.t;
}

/// Passes 1b-3 for the `count` touching pairs collected in `b`.
template <class Law, bool Friction, bool Damped, bool Advance, bool Split>
[[gnu::noinline]] void flushBatch(Simulation::State& s, const Coefficients& c, PairBatch& b,
                                  int count, const Targets& to, RowSums& rowSums,
                                  Diagnostics& diagnostics) {
  V3* force = s.force.data();
  V3* torque = s.torque.data();
  RowSums sums = rowSums;  // locals, kept in registers (not re-read through the references)
  Diagnostics diag = diagnostics;
  const V3* vel = s.vel.data();
  const V3* spin = s.spin.data();
  const double* radius = s.radius.data();
  const double* invMass = s.invMass.data();
  V3* spring = s.list.spring.data();
  for (int m = 0; m < count; ++m) {  // 1b: gather the rest of the inputs
    const std::int32_t i = b.row[m], j = b.j[m];
    b.radsum[m] = radius[i] + radius[j];
    const V3 v = vel[i] - vel[j];
    b.vx[m] = v.x;
    b.vy[m] = v.y;
    b.vz[m] = v.z;
    b.meff[m] = invMass[i] + invMass[j];  // inverted in the SIMD pass
    if constexpr (Friction) {
      const V3 w = radius[i] * spin[i] + radius[j] * spin[j];
      b.wx[m] = w.x;
      b.wy[m] = w.y;
      b.wz[m] = w.z;
      const V3 sp = spring[b.k[m]];
      b.sx[m] = sp.x;
      b.sy[m] = sp.y;
      b.sz[m] = sp.z;
    }
  }
  const int padded = (count + 7) & ~7;
  for (int m = count; m < padded; ++m) {  // harmless lanes, never written back
    b.dx[m] = 1.0;
    b.dy[m] = b.dz[m] = 0.0;
    b.radsum[m] = 1.5;
    b.vx[m] = b.vy[m] = b.vz[m] = 0.0;
    b.wx[m] = b.wy[m] = b.wz[m] = 0.0;
    b.sx[m] = b.sy[m] = b.sz[m] = 0.0;
    b.meff[m] = 1.0;
  }
  batchForces<Law, Friction, Damped, Advance>(b, c, padded);
  for (int m = 0; m < count; ++m) {  // 3: write back in row order
    const std::int32_t i = b.row[m], j = b.j[m];
    if (i != sums.row) {
      if (sums.row >= 0) addRowSum<Friction, Split>(to, force, torque, sums);
      sums = RowSums{i, {}, {}};
    }
    const V3 total{b.fx[m], b.fy[m], b.fz[m]};
    sums.f += total;
    const V3 lever = Friction ? V3{b.lx[m], b.ly[m], b.lz[m]} : V3{};
    if (Split && (j >= to.nMobile || (to.flag[j] & Simulation::State::kFusedEarly))) {
      // rare: a shared partner (logged unless this thread uses it first) or a frozen one
      if (j < to.nMobile && to.firstUser[j] != to.thread) {
        to.logs[to.finisher[j]].push_back({j, 1, total, lever, radius[j]});
      } else if (j < to.nMobile || to.frozenToMain) {
        force[j] -= total;
        if constexpr (Friction) subtractScaled(torque[j], radius[j], lever);
      }
    } else {
      force[j] -= total;
      if constexpr (Friction) subtractScaled(torque[j], radius[j], lever);
    }
    if constexpr (Friction) {
      sums.t -= radius[i] * lever;
      if constexpr (Advance) spring[b.k[m]] = {b.sx[m], b.sy[m], b.sz[m]};
      diag.maxCoulomb = std::max(diag.maxCoulomb, b.ratio[m]);
    }
    if (b.overlap[m] > diag.maxOverlap) {
      diag.maxOverlap = b.overlap[m];
      diag.i = i;
      diag.j = j;
    }
  }
  rowSums = sums;
  diagnostics = diag;
}

/// The pair loop over rows, resumable: sweep() may be called for consecutive row ranges (the
/// batch and the running row sum carry over, so where the ranges are cut changes nothing),
/// and finish() writes what is pending. Rows below completed() have all their forces written.
template <class Law, bool Friction, bool Damped, bool Advance, bool Split = false>
struct RowSweep {
  PairBatch b;
  RowSums sums;
  int m = 0;
  Diagnostics diag;

  [[gnu::noinline]] void sweep(Simulation::State& s, const Coefficients& c, std::int32_t rowBegin,
                               std::int32_t rowEnd, const Targets& to) {
    const V3* pos = s.pos.data();
    const double* radius = s.radius.data();
    const std::int32_t* start = s.list.start.data();
    const std::int32_t* nbr = s.list.j.data();
    const std::uint8_t* shift = s.list.shift.data();
    [[maybe_unused]] V3* spring = s.list.spring.data();
    const V3* shiftTable = s.shiftTable.data();
    int slot = m;  // a local, kept in a register
    for (std::int32_t i = rowBegin; i < rowEnd; ++i) {
      const V3 xi = pos[i];
      const double ri = radius[i];
      for (std::int32_t k = start[i]; k < start[i + 1]; ++k) {
        // 1: every pair is written to slot m; only a touching pair advances m
        const std::int32_t j = nbr[k];
        const V3 d = xi - pos[j] + shiftTable[shift[k]];
        const double r2 = dot(d, d);
        const double radsum = ri + radius[j];
        const bool touching = r2 < radsum * radsum;
        b.dx[slot] = d.x;
        b.dy[slot] = d.y;
        b.dz[slot] = d.z;
        b.row[slot] = i;
        b.j[slot] = j;
        b.k[slot] = k;
        if constexpr (Friction && Advance) {
          // a pair that stopped touching forgets its spring (pairs apart have zero springs, so
          // this branch is rarely taken and well predicted, unlike the contact test itself)
          const std::uint64_t keep = 0 - static_cast<std::uint64_t>(touching);  // all ones or 0
          V3& sp = spring[k];
          sp.x = std::bit_cast<double>(std::bit_cast<std::uint64_t>(sp.x) & keep);
          sp.y = std::bit_cast<double>(std::bit_cast<std::uint64_t>(sp.y) & keep);
          sp.z = std::bit_cast<double>(std::bit_cast<std::uint64_t>(sp.z) & keep);
        }
        slot += touching ? 1 : 0;
        if (slot == kBatch) {
          flushBatch<Law, Friction, Damped, Advance, Split>(s, c, b, slot, to, sums, diag);
          slot = 0;
        }
      }
    }
    m = slot;
  }

  /// Every row below this has its forces written (pairs pending in the batch, and the running
  /// sum of the last row written back, are at or above it); `swept`: one past the last row.
  std::int32_t completed(std::int32_t swept) const {
    if (sums.row >= 0) return sums.row;
    return m > 0 ? b.row[0] : swept;
  }

  void finish(Simulation::State& s, const Coefficients& c, const Targets& to) {
    flushBatch<Law, Friction, Damped, Advance, Split>(s, c, b, m, to, sums, diag);
    m = 0;
    if (sums.row >= 0) addRowSum<Friction, Split>(to, s.force.data(), s.torque.data(), sums);
    sums = RowSums{};
  }
};

template <class Law, bool Friction, bool Damped, bool Advance>
void pairRows(Simulation::State& s, const Coefficients& c, std::int32_t rowBegin,
              std::int32_t rowEnd, Diagnostics& result) {
  RowSweep<Law, Friction, Damped, Advance> sweep;
  sweep.diag = result;  // a local copy, written back once: threads never share a line
  const Targets to;
  sweep.sweep(s, c, rowBegin, rowEnd, to);
  sweep.finish(s, c, to);
  result = sweep.diag;
}

/// A wall spring out of contact is forgotten, written only where one is stored (almost never),
/// so that the array is read, not dirtied, for every particle every step.
inline void forgetSpring(V3& spring) {
  if (spring.x != 0.0 || spring.y != 0.0 || spring.z != 0.0) spring = {};
}

/// Contacts of mobile particle i with the flat base and the cylinder wall (walls: m_eff = m).
template <class Law, bool Friction, bool Damped, bool Advance, class Sink>
[[gnu::always_inline]] inline void wallContacts(const Simulation::State& s, const Coefficients& c,
                                                std::size_t i, V3* baseSpring, V3* cylinderSpring,
                                                Sink&& sink) {
  const V3 x = s.pos[i];
  const double ri = s.radius[i];
  if (s.baseWall) {
    const double gap = x.z - s.baseZ;
    if (gap < ri) {
      const V3 n{0.0, 0.0, 1.0};
      V3 fn, ft;
      const V3 rolled = Friction ? ri * s.spin[i] : V3{};
      const double ratio = contactForce<Law, Friction, Damped, Advance>(
          c, n, ri - gap, 2.0 * ri, s.mass[i], s.vel[i], rolled, baseSpring[i], fn, ft);
      sink(schema::WallKind::Base, n, ri - gap, V3{x.x, x.y, s.baseZ}, fn, ft, ratio);
    } else if constexpr (Friction && Advance) {
      forgetSpring(baseSpring[i]);
    }
  }
  if (s.cylinderWall) {
    const double rho = std::sqrt(x.x * x.x + x.y * x.y);
    const double overlap = rho + ri - s.cylinderRadius;
    if (overlap > 0.0 && rho > 0.0) {
      const V3 n{-x.x / rho, -x.y / rho, 0.0};
      V3 fn, ft;
      const V3 rolled = Friction ? ri * s.spin[i] : V3{};
      const double ratio = contactForce<Law, Friction, Damped, Advance>(
          c, n, overlap, 2.0 * ri, s.mass[i], s.vel[i], rolled, cylinderSpring[i], fn, ft);
      const V3 point{-n.x * s.cylinderRadius, -n.y * s.cylinderRadius, x.z};
      sink(schema::WallKind::Cylinder, n, overlap, point, fn, ft, ratio);
    } else if constexpr (Friction && Advance) {
      forgetSpring(cylinderSpring[i]);
    }
  }
}

/// Phase 1 of a force evaluation on one thread (a step on one thread, and the setup
/// evaluation on any): the pairs of every row into the main arrays. With Advance the springs
/// are integrated (a time step; kickDrift has cleared the mobile forces); without, they are
/// only read (the setup evaluation before the first step, as LAMMPS does it, so that a run
/// started from a state matches LAMMPS from step 1).
template <class Law, bool Friction, bool Damped, bool Advance>
void pairPhaseT(Simulation::State& s, int) {
  const Coefficients c = coefficientsOf(s.spec);
  const std::size_t lo = Advance ? s.nMobile : 0;
  std::fill(s.force.begin() + static_cast<std::ptrdiff_t>(lo), s.force.end(), V3{});
  if constexpr (Friction)
    std::fill(s.torque.begin() + static_cast<std::ptrdiff_t>(lo), s.torque.end(), V3{});
  pairRows<Law, Friction, Damped, Advance>(s, c, 0, static_cast<std::int32_t>(s.nMobile),
                                           s.threadDiagnostics[0]);
}

/// Phase 2 for one mobile particle i, its pair sums complete: the wall contacts and gravity;
/// with Advance (a step), also the step's closing half kick, and the squared drift from the
/// list's reference position that the next step's kick + drift will give (State::kickDrift's
/// arithmetic), folded into `predicted`: the list-rebuild test is known before the next step
/// starts (a fused step needs it).
template <class Law, bool Friction, bool Damped, bool Advance>
[[gnu::always_inline]] inline void finishParticle(Simulation::State& s, const Coefficients& c,
                                                  std::size_t i, Diagnostics& d,
                                                  double& predicted) {
  wallContacts<Law, Friction, Damped, Advance>(
      s, c, i, s.baseSpring.data(), s.cylinderSpring.data(),
      [&](schema::WallKind, const V3& nrm, double overlap, const V3&, const V3& fn, const V3& ft,
          double ratio) {
        s.force[i] += fn + ft;
        if constexpr (Friction) {
          s.torque[i] -= s.radius[i] * cross(nrm, ft);
          d.maxCoulomb = std::max(d.maxCoulomb, ratio);
        }
        if (overlap > d.maxOverlap) {
          d.maxOverlap = overlap;
          d.i = static_cast<std::int64_t>(i);
          d.j = -1;
        }
      });
  s.force[i].z -= s.mass[i] * s.spec.gravity;
  if constexpr (Advance) {
    const double half = 0.5 * c.dt;
    // written out as fma (State::fusedMultiplyAdd): the same bits wherever this is inlined
    s.vel[i] = Simulation::State::fusedMultiplyAdd(half * s.invMass[i], s.force[i], s.vel[i]);
    if constexpr (Friction) {
      s.spin[i] =
          Simulation::State::fusedMultiplyAdd(half * s.invInertia[i], s.torque[i], s.spin[i]);
    }
    predicted = std::max(predicted, s.nextDrift2(i, c.dt, half));
  }
}

/// Phase 2 on one thread, after phase 1, for every mobile particle (the closing half kick
/// while the particle's force is in cache: one pass over the particles less).
template <class Law, bool Friction, bool Damped, bool Advance>
void finishPhaseT(Simulation::State& s, int) {
  const Coefficients c = coefficientsOf(s.spec);
  Diagnostics& d = s.wallDiagnostics[0];
  double predicted = 0.0;
  for (std::size_t i = 0; i < s.nMobile; ++i) {
    finishParticle<Law, Friction, Damped, Advance>(s, c, i, d, predicted);
  }
  s.threadPrediction[0] = predicted;
}

/// State::kickDriftParticle over [lo, hi).
template <bool Friction>
[[gnu::noinline]] void kickDriftRange(Simulation::State& s, std::size_t lo, std::size_t hi) {
  const double dt = s.spec.dt, half = 0.5 * s.spec.dt;
  for (std::size_t i = lo; i < hi; ++i) s.kickDriftParticle<Friction>(i, dt, half);
}

/// finishParticle over [lo, hi) (a step); returns the largest predicted squared drift.
template <class Law, bool Friction, bool Damped>
[[gnu::noinline]] double finishRange(Simulation::State& s, const Coefficients& c, std::size_t lo,
                                     std::size_t hi, Diagnostics& result) {
  Diagnostics d = result;
  double predicted = 0.0;
  for (std::size_t i = lo; i < hi; ++i)
    finishParticle<Law, Friction, Damped, true>(s, c, i, d, predicted);
  result = d;
  return predicted;
}

/// A step of thread t in one sweep over its rows (the fused step; see FusedSchedule): block by
/// block, the kick + drift runs just ahead of the rows that read the particles, and the
/// walls + closing kick just behind the last row that uses them, so each particle is brought
/// into cache once per step instead of once per pass. Each particle's arithmetic is the
/// phased step's on one thread, in the same order; only when it happens moves (bitwise the
/// same result, on any number of threads). A step that rebuilds the list sweeps too, after
/// every particle was kicked and drifted (sweepDrifts false). Part 1 of 3: the thread's log
/// emptied, and its shared particles kicked and drifted.
template <bool Friction>
void fusedEarlyT(Simulation::State& s, int t) {
  const auto tt = static_cast<std::size_t>(t);
  if (t == 0) {  // the frozen rows of the main arrays (their forces are never used)
    std::fill(s.force.begin() + static_cast<std::ptrdiff_t>(s.nMobile), s.force.end(), V3{});
    if constexpr (Friction)
      std::fill(s.torque.begin() + static_cast<std::ptrdiff_t>(s.nMobile), s.torque.end(), V3{});
  }
  const std::size_t threads = s.chunk.size() - 1;
  for (std::size_t f = 0; f < threads; ++f) s.sharedLog[tt * threads + f].clear();
  if (!s.sweepDrifts) return;
  const double dt = s.spec.dt, half = 0.5 * s.spec.dt;
  for (const std::int32_t i : s.fusedSchedule[tt].kicks)
    s.kickDriftParticle<Friction>(static_cast<std::size_t>(i), dt, half);
}

/// Part 2 of 3: the sweep (after every thread's part 1). Split: more than one thread.
template <class Law, bool Friction, bool Damped, bool Split>
void fusedSweepT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const auto tt = static_cast<std::size_t>(t);
  const Simulation::State::FusedSchedule& plan = s.fusedSchedule[tt];
  Targets to;
  to.flag = s.fusedFlag.data();
  to.firstUser = s.firstUser.data();
  to.thread = t;
  to.nMobile = static_cast<std::int32_t>(s.nMobile);
  to.frozenToMain = t == 0;
  to.logs = &s.sharedLog[tt * (s.chunk.size() - 1)];
  to.finisher = s.finisher.data();
  Diagnostics& d = s.wallDiagnostics[tt];
  double predicted = 0.0;
  // kick + drift up to `drift`, skipping the early particles; finish up to `finish`, skipping
  // the deferred ones (both lists sorted)
  auto drift = static_cast<std::size_t>(s.chunk[tt]);
  if (!s.sweepDrifts) drift = static_cast<std::size_t>(s.chunk[tt + 1]);
  auto finish = static_cast<std::size_t>(s.chunk[tt]);
  std::size_t nextEarly = 0, nextDeferred = 0;
  auto driftTo = [&](std::size_t end) {
    while (drift < end) {
      const std::size_t stop = nextEarly < plan.early.size()
                                   ? std::min(end, static_cast<std::size_t>(plan.early[nextEarly]))
                                   : end;
      if (drift < stop) {
        kickDriftRange<Friction>(s, drift, stop);
        drift = stop;
      }
      if (drift < end) {  // an early one (done in part 1)
        ++drift;
        ++nextEarly;
      }
    }
  };
  auto finishTo = [&](std::size_t end) {
    while (finish < end) {
      const std::size_t stop =
          nextDeferred < plan.deferred.size()
              ? std::min(end, static_cast<std::size_t>(plan.deferred[nextDeferred]))
              : end;
      if (finish < stop) {
        predicted = std::max(predicted, finishRange<Law, Friction, Damped>(s, c, finish, stop, d));
        finish = stop;
      }
      if (finish < end) {  // a deferred one (part 3)
        ++finish;
        ++nextDeferred;
      }
    }
  };
  RowSweep<Law, Friction, Damped, true, Split> sweep;
  sweep.diag = s.threadDiagnostics[tt];
  const std::size_t blocks = plan.blockRow.size() - 1;
  std::size_t finished = 0;  // blocks whose rows are all written (their finishEnd is safe)
  for (std::size_t k = 0; k < blocks; ++k) {
    driftTo(static_cast<std::size_t>(plan.driftEnd[k]));
    sweep.sweep(s, c, plan.blockRow[k], plan.blockRow[k + 1], to);
    const std::int32_t done = sweep.completed(plan.blockRow[k + 1]);
    while (finished <= k && plan.blockRow[finished + 1] <= done) ++finished;
    if (finished > 0) finishTo(static_cast<std::size_t>(plan.finishEnd[finished - 1]));
  }
  sweep.finish(s, c, to);
  s.threadDiagnostics[tt] = sweep.diag;
  finishTo(static_cast<std::size_t>(s.chunk[tt + 1]));
  s.threadPrediction[tt] = predicted;
}

/// Part 3 of 3 (after every thread's sweep): the thread's share of the deferred particles.
/// A shared one gets the logs of the threads after its first user folded onto the sums that
/// thread made, in thread order (row order, as on one thread); then each is finished.
template <class Law, bool Friction, bool Damped>
void fusedLateT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const auto tt = static_cast<std::size_t>(t);
  const Simulation::State::FusedSchedule& plan = s.fusedSchedule[tt];
  V3* force = s.force.data();
  V3* torque = s.torque.data();
  const std::size_t threads = s.chunk.size() - 1;
  for (std::size_t u = 0; u < threads; ++u) {  // writers in thread order
    for (const Simulation::State::SharedEntry& e : s.sharedLog[u * threads + tt]) {
      if (e.pair) {
        force[e.i] -= e.f;
        if constexpr (Friction) subtractScaled(torque[e.i], e.r, e.t);
      } else {
        force[e.i] += e.f;
        if constexpr (Friction) torque[e.i] += e.t;
      }
    }
  }
  Diagnostics& d = s.wallDiagnostics[tt];
  double predicted = s.threadPrediction[tt];
  for (const std::int32_t i : plan.finishes) {
    finishParticle<Law, Friction, Damped, true>(s, c, static_cast<std::size_t>(i), d, predicted);
  }
  s.threadPrediction[tt] = predicted;
}

/// Wraps a point into the periodic cell.
V3 wrapPoint(const Simulation::State& s, V3 p) {
  double* c[3] = {&p.x, &p.y, &p.z};
  for (int a = 0; a < 3; ++a) {
    if (s.periodic[static_cast<std::size_t>(a)]) {
      const double l = s.length[static_cast<std::size_t>(a)];
      *c[a] -= l * std::floor(*c[a] / l);
    }
  }
  return p;
}

template <class Law, bool Friction, bool Damped>
void collectContactsT(const Simulation::State& s, std::vector<schema::Contact>& out) {
  const Coefficients c = coefficientsOf(s.spec);
  auto vec = [](const V3& v) { return schema::Vec3{v.x, v.y, v.z}; };
  for (std::size_t i = 0; i < s.nTotal; ++i) {
    for (std::int32_t k = s.list.start[i]; k < s.list.start[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(s.list.j[static_cast<std::size_t>(k)]);
      const V3 d = s.pos[i] - s.pos[j] + s.shiftTable[s.list.shift[static_cast<std::size_t>(k)]];
      const double r2 = dot(d, d);
      const double radsum = s.radius[i] + s.radius[j];
      if (r2 >= radsum * radsum) continue;
      const double r = std::sqrt(r2);
      const double overlap = radsum - r;
      V3 n = (1.0 / r) * d;
      const double meff = 1.0 / (s.invMass[i] + s.invMass[j]);
      V3 spring = s.list.spring[static_cast<std::size_t>(k)];
      V3 fn, ft;
      const V3 rolled = Friction ? s.radius[i] * s.spin[i] + s.radius[j] * s.spin[j] : V3{};
      contactForce<Law, Friction, Damped, false>(c, n, overlap, radsum, meff, s.vel[i] - s.vel[j],
                                                 rolled, spring, fn, ft);
      // contact point: the middle of the overlap, on the line of centres
      V3 point = s.pos[i] - (s.radius[i] - 0.5 * overlap) * n;
      std::size_t a = i, b = j;
      const bool frozenA = a >= s.nMobile, frozenB = b >= s.nMobile;
      // i is the mobile particle of a pf contact, the smaller id of a pp contact
      if (frozenA || (!frozenB && s.tag[a] > s.tag[b])) {
        std::swap(a, b);
        fn = -1.0 * fn;
        ft = -1.0 * ft;
        n = -1.0 * n;
      }
      schema::Contact contact;
      contact.i = s.tag[a];
      contact.j = s.tag[b];
      contact.kind = (frozenA || frozenB) ? schema::ContactKind::ParticleFrozen
                                          : schema::ContactKind::ParticleParticle;
      contact.normalForce = vec(fn);
      contact.tangentialForce = vec(ft);
      contact.point = vec(wrapPoint(s, point));
      contact.normal = vec(n);
      contact.overlap = overlap;
      out.push_back(contact);
    }
  }
  std::vector<V3> baseSpring(s.baseSpring), cylinderSpring(s.cylinderSpring);
  for (std::size_t i = 0; i < s.nMobile; ++i) {
    wallContacts<Law, Friction, Damped, false>(
        s, c, i, baseSpring.data(), cylinderSpring.data(),
        [&](schema::WallKind wall, const V3& nrm, double overlap, const V3& point, const V3& fn,
            const V3& ft, double) {
          schema::Contact contact;
          contact.i = s.tag[i];
          contact.j = -1;
          contact.kind = schema::ContactKind::ParticleWall;
          contact.wall = wall;
          contact.normalForce = vec(fn);
          contact.tangentialForce = vec(ft);
          contact.point = vec(wrapPoint(s, point));
          contact.normal = vec(nrm);
          contact.overlap = overlap;
          out.push_back(contact);
        });
  }
}

template <class Law, bool Friction, bool Damped>
void select(Simulation::State& s) {
  s.kernelFriction = Friction;
  s.kernelDamped = Damped;
  s.pairPhase = &pairPhaseT<Law, Friction, Damped, true>;
  s.finishKickPhase = &finishPhaseT<Law, Friction, Damped, true>;
  s.fusedEarly = &fusedEarlyT<Friction>;
  s.fusedSweep = s.threadCount() > 1 ? &fusedSweepT<Law, Friction, Damped, true>
                                     : &fusedSweepT<Law, Friction, Damped, false>;
  s.fusedLate = &fusedLateT<Law, Friction, Damped>;
  s.setupPairPhase = &pairPhaseT<Law, Friction, Damped, false>;
  s.setupFinishPhase = &finishPhaseT<Law, Friction, Damped, false>;
  s.collectContacts = &collectContactsT<Law, Friction, Damped>;
}

template <class Law>
void selectFriction(Simulation::State& s) {
  if (s.spec.mu == 0.0) {
    select<Law, false, false>(s);
  } else if (s.spec.gammaT == 0.0) {
    select<Law, true, false>(s);
  } else {
    select<Law, true, true>(s);
  }
}

/// Elastic energy of every contact under Law: the normal springs and, with friction, the
/// tangential ones (ContactLaws.hpp) [m g d].
template <class Law>
double elasticEnergyT(const Simulation::State& s) {
  const SceneSpec& spec = s.spec;
  const bool friction = spec.mu > 0.0;
  double e = 0.0;
  auto add = [&](const V3& spring, double overlap, double diameter) {
    e += Law::normalEnergy(spec.kn, overlap, diameter);
    if (friction) e += Law::tangentialEnergy(spec.kt, overlap, diameter, dot(spring, spring));
  };
  for (std::size_t i = 0; i < s.nTotal; ++i) {
    for (std::int32_t k = s.list.start[i]; k < s.list.start[i + 1]; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const auto j = static_cast<std::size_t>(s.list.j[kk]);
      const V3 d = s.pos[i] - s.pos[j] + s.shiftTable[s.list.shift[kk]];
      const double radsum = s.radius[i] + s.radius[j];
      const double r = std::sqrt(dot(d, d));
      if (r < radsum) add(s.list.spring[kk], radsum - r, radsum);
    }
  }
  for (std::size_t i = 0; i < s.nMobile; ++i) {
    const double diameter = 2.0 * s.radius[i];
    if (s.baseWall && s.pos[i].z - s.baseZ < s.radius[i]) {
      add(s.baseSpring[i], s.radius[i] - (s.pos[i].z - s.baseZ), diameter);
    }
    if (s.cylinderWall) {
      const double rho = std::sqrt(s.pos[i].x * s.pos[i].x + s.pos[i].y * s.pos[i].y);
      const double overlap = rho + s.radius[i] - s.cylinderRadius;
      if (overlap > 0.0) add(s.cylinderSpring[i], overlap, diameter);
    }
  }
  return e;
}

}  // namespace

void Simulation::State::selectKernels() {
  std::visit([&]<class Law>(Law) { selectFriction<Law>(*this); }, contactLawModel(spec.law));
}

double Simulation::State::elasticEnergy() const {
  return std::visit([&]<class Law>(Law) { return elasticEnergyT<Law>(*this); },
                    contactLawModel(spec.law));
}

}  // namespace granular::engine
