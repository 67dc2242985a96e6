// The pair loop and the contact kernel (DESIGN §1; paper Eqs. 1-2). One kernel, specialised at
// compile time by the law (Hooke/Hertz), friction (mu > 0) and tangential damping (gamma_t > 0).
// The order is fixed here: normal spring + damping -> tangential spring + damping -> Coulomb cap.

#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "State.hpp"
#include "granular/engine/ContactLaws.hpp"

namespace granular::engine {
namespace {

/// Coefficients the kernel reads, copied once per evaluation so the loop sees locals.
struct Coefficients {
  double kn, kt, gammaN, gammaT, mu, dt;
};

Coefficients coefficientsOf(const SceneSpec& s) {
  return {s.kn, s.kt, s.gammaN, s.gammaT, s.mu, s.dt};
}

/// Forces of one contact on i. n: unit normal from j (or the wall) to i; overlap delta > 0;
/// contactDiameter: d of f(delta/d); effectiveMass m_eff; relativeVelocity v_i - v_j;
/// rolledSpin r_i w_i + r_j w_j. With Advance the spring is integrated, projected into the
/// tangent plane and truncated; without it (output) the spring is only read.
/// Returns |F_t| / (mu |F_n|) after the cap for a contact at the Coulomb limit, 0 otherwise
/// (an uncapped contact is below 1 by construction, and skipping its ratio saves a division).
template <class Law, bool Friction, bool Damped, bool Advance>
inline double contactForce(const Coefficients& c, const V3& n, double overlap,
                           double contactDiameter, double effectiveMass,
                           const V3& relativeVelocity, const V3& rolledSpin, V3& spring,
                           V3& normalForce, V3& tangentialForce) {
  const double f = Law::factor(overlap, contactDiameter);
  // normal: f (k_n delta - m_eff gamma_n v_n) n
  const double vn = dot(relativeVelocity, n);
  const double normalMagnitude = f * (c.kn * overlap - effectiveMass * c.gammaN * vn);
  normalForce = normalMagnitude * n;
  if constexpr (!Friction) {
    tangentialForce = {};
    return 0.0;
  } else {
    // relative surface velocity, tangential part: v_t - (r_i w_i + r_j w_j) x n
    const V3 vt = relativeVelocity - vn * n;
    const V3 vSurface = vt - cross(rolledSpin, n);
    if constexpr (Advance) {
      // integrate the spring, then rotate it into the current tangent plane
      spring += c.dt * vSurface;
      spring -= dot(spring, n) * n;
    }
    V3 ft = -(f * c.kt) * spring;
    if constexpr (Damped) ft -= (f * effectiveMass * c.gammaT) * vSurface;
    const double cap = c.mu * std::fabs(normalMagnitude);
    const double ft2 = dot(ft, ft);
    double ratio = 0.0;  // only contacts at the cap report their ratio (the others are < 1)
    if (ft2 > cap * cap) {
      // Coulomb: rescale so that |F_t| = mu |F_n|, the damping part included
      const double scale = cap / std::sqrt(ft2);
      if constexpr (Advance) {
        const double springNorm2 = dot(spring, spring);
        if (springNorm2 != 0.0) {
          if constexpr (Damped) {
            const V3 dampingShift = (effectiveMass * c.gammaT / c.kt) * vSurface;
            spring = scale * (spring + dampingShift) - dampingShift;
          } else {
            spring = scale * spring;
          }
        }
      }
      ft = scale * ft;
      ratio = cap > 0.0 ? std::sqrt(dot(ft, ft)) / cap : 0.0;
    }
    tangentialForce = ft;
    return ratio;
  }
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
};

/// Pass 2: the contact law (paper Eqs. 1-2, the order of contactForce) over lanes [0, count),
/// count a multiple of 8 (padded), so no lane runs in a scalar remainder loop.
template <class Law, bool Friction, bool Damped, bool Advance>
void batchForces(PairBatch& b, const Coefficients& c, int count) {
#pragma omp simd
  for (int m = 0; m < count; ++m) {
    const double r = std::sqrt(b.dx[m] * b.dx[m] + b.dy[m] * b.dy[m] + b.dz[m] * b.dz[m]);
    const double overlap = b.radsum[m] - r;
    const double inv = 1.0 / r;
    const double nx = inv * b.dx[m], ny = inv * b.dy[m], nz = inv * b.dz[m];
    const double f = Law::factor(overlap, b.radsum[m]);
    const double meff = 1.0 / b.meff[m];
    const double vx = b.vx[m], vy = b.vy[m], vz = b.vz[m];
    const double vn = vx * nx + vy * ny + vz * nz;
    const double normalMagnitude = f * (c.kn * overlap - meff * c.gammaN * vn);
    double fx = normalMagnitude * nx, fy = normalMagnitude * ny, fz = normalMagnitude * nz;
    b.overlap[m] = overlap;
    if constexpr (Friction) {
      const double wx = b.wx[m], wy = b.wy[m], wz = b.wz[m];
      // v_surface = v_t - (r_i w_i + r_j w_j) x n
      const double vsx = (vx - vn * nx) - (wy * nz - wz * ny);
      const double vsy = (vy - vn * ny) - (wz * nx - wx * nz);
      const double vsz = (vz - vn * nz) - (wx * ny - wy * nx);
      double sx = b.sx[m], sy = b.sy[m], sz = b.sz[m];
      if constexpr (Advance) {
        sx += c.dt * vsx;
        sy += c.dt * vsy;
        sz += c.dt * vsz;
        const double sn = sx * nx + sy * ny + sz * nz;
        sx -= sn * nx;
        sy -= sn * ny;
        sz -= sn * nz;
      }
      const double fkt = f * c.kt;
      double tx = -fkt * sx, ty = -fkt * sy, tz = -fkt * sz;
      if constexpr (Damped) {
        const double g = f * meff * c.gammaT;
        tx -= g * vsx;
        ty -= g * vsy;
        tz -= g * vsz;
      }
      const double cap = c.mu * std::fabs(normalMagnitude);
      const double ft2 = tx * tx + ty * ty + tz * tz;
      const bool capped = ft2 > cap * cap;
      // computed in every lane (0/0 in lanes that are not capped is selected away)
      const double capScale = cap / std::sqrt(ft2);
      const double scale = capped ? capScale : 1.0;
      if constexpr (Advance) {
        const bool rescale = capped & ((sx * sx + sy * sy + sz * sz) != 0.0);
        if constexpr (Damped) {
          const double h = meff * c.gammaT / c.kt;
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
        b.sx[m] = sx;
        b.sy[m] = sy;
        b.sz[m] = sz;
      }
      tx *= scale;
      ty *= scale;
      tz *= scale;
      const double capOrOne = cap > 0.0 ? cap : 1.0;
      const double cappedRatio = std::sqrt(tx * tx + ty * ty + tz * tz) / capOrOne;
      b.ratio[m] = (capped & (cap > 0.0)) ? cappedRatio : 0.0;
      b.lx[m] = ny * tz - nz * ty;
      b.ly[m] = nz * tx - nx * tz;
      b.lz[m] = nx * ty - ny * tx;
      fx += tx;
      fy += ty;
      fz += tz;
    }
    b.fx[m] = fx;
    b.fy[m] = fy;
    b.fz[m] = fz;
  }
}

/// Running sums of the row being written back (a row may span batches).
struct RowSums {
  std::int32_t row = -1;
  V3 f{}, t{};
};

/// Where a thread's pair forces go: a row's own sum and a partner j it owns into force/torque,
/// any other partner into otherForce/otherTorque. A phased step owns every partner (thread 0
/// writes the main arrays, the others their buffers); a fused step owns its mobile particles
/// (and thread 0 the frozen ones), the rest going to its buffer.
struct Targets {
  V3* force;
  V3* torque;
  V3* otherForce;
  V3* otherTorque;
  std::uint32_t ownLo = 0, ownSpan = ~std::uint32_t{0};
  std::int32_t frozenFrom = std::numeric_limits<std::int32_t>::max();  ///< owned from here up
  bool owns(std::int32_t j) const {
    return static_cast<std::uint32_t>(j) - ownLo < ownSpan || j >= frozenFrom;
  }
};

/// Passes 1b-3 for the `count` touching pairs collected in `b`.
template <class Law, bool Friction, bool Damped, bool Advance, bool Split>
[[gnu::noinline]] void flushBatch(Simulation::State& s, const Coefficients& c, PairBatch& b,
                                  int count, const Targets& to, RowSums& rowSums,
                                  Diagnostics& diagnostics) {
  V3* force = to.force;
  V3* torque = to.torque;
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
      if (sums.row >= 0) {
        force[sums.row] += sums.f;
        if constexpr (Friction) torque[sums.row] += sums.t;
      }
      sums = RowSums{i, {}, {}};
    }
    const V3 total{b.fx[m], b.fy[m], b.fz[m]};
    sums.f += total;
    const bool own = !Split || to.owns(j);  // Split: the partner may be another thread's
    (own ? force : to.otherForce)[j] -= total;
    if constexpr (Friction) {
      const V3 lever{b.lx[m], b.ly[m], b.lz[m]};
      sums.t -= radius[i] * lever;
      (own ? torque : to.otherTorque)[j] -= radius[j] * lever;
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

  [[gnu::noinline]] void sweep(Simulation::State& s, const Coefficients& c,
                               std::int32_t rowBegin, std::int32_t rowEnd, const Targets& to) {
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
    if (sums.row >= 0) {
      to.force[sums.row] += sums.f;
      if constexpr (Friction) to.torque[sums.row] += sums.t;
    }
    sums = RowSums{};
  }
};

template <class Law, bool Friction, bool Damped, bool Advance>
void pairRows(Simulation::State& s, const Coefficients& c, std::int32_t rowBegin,
              std::int32_t rowEnd, V3* force, V3* torque, Diagnostics& result) {
  RowSweep<Law, Friction, Damped, Advance> sweep;
  sweep.diag = result;  // a local copy, written back once: threads never share a line
  const Targets to{force, torque, force, torque};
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
[[gnu::always_inline]] inline void wallContacts(const Simulation::State& s, const Coefficients& c, std::size_t i,
                         V3* baseSpring, V3* cylinderSpring, Sink&& sink) {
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

/// Phase 1 of a force evaluation, run by thread t of nt (or in turn by one thread): clears
/// the thread's force buffer over the range its pairs touch (thread 0 clears the main arrays)
/// and accumulates the pairs of its rows. With Advance the springs are integrated (a time
/// step); without, they are only read (the setup evaluation before the first step, as LAMMPS
/// does it, so that a run started from a state matches LAMMPS from step 1).
template <class Law, bool Friction, bool Damped, bool Advance>
void pairPhaseT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const auto tt = static_cast<std::size_t>(t);
  V3* force = t == 0 ? s.force.data() : s.threadForce[tt - 1].data();
  V3* torque = t == 0 ? s.torque.data() : s.threadTorque[tt - 1].data();
  // thread 0 writes into the main arrays: in a step kickDrift has cleared their mobile rows
  // (each thread its own, so that the clearing is shared), and only the frozen rows are left;
  // the others clear their buffers over the index blocks their pairs write
  if (t == 0) {
    const std::size_t lo = Advance ? s.nMobile : 0;
    std::fill(force + lo, force + s.nTotal, V3{});
    if constexpr (Friction) std::fill(torque + lo, torque + s.nTotal, V3{});
  } else {
    for (const std::int32_t b : s.touchBlocks[tt]) {
      const std::size_t lo = static_cast<std::size_t>(b) * Simulation::State::kTouchBlock;
      const std::size_t hi = std::min(s.nTotal, lo + Simulation::State::kTouchBlock);
      std::fill(force + lo, force + hi, V3{});
      if constexpr (Friction) std::fill(torque + lo, torque + hi, V3{});
    }
  }
  pairRows<Law, Friction, Damped, Advance>(s, c, s.chunk[tt], s.chunk[tt + 1], force, torque,
                                           s.threadDiagnostics[tt]);
  if (t == 0 && s.nTotal > s.nMobile) {
    // the frozen particles' rows: empty in a list built now (a mobile-frozen pair is in the
    // mobile row), but a list restored from an older checkpoint keeps them until its rebuild
    pairRows<Law, Friction, Damped, Advance>(s, c, static_cast<std::int32_t>(s.nMobile),
                                             static_cast<std::int32_t>(s.nTotal), force, torque,
                                             s.threadDiagnostics[tt]);
  }
}

/// Phase 2 for one mobile particle i: adds the other threads' buffers in thread order
/// (deterministic), the wall contacts and gravity; with Advance (a step), also the step's
/// closing half kick, and the squared drift from the list's reference position that the next
/// step's kick + drift will give (State::kickDrift's arithmetic), folded into `predicted`: the
/// list-rebuild test is known before the next step starts (the fused step needs it).
/// What finishParticle adds to a particle's own sums first: nothing (no other thread wrote
/// to it), the phased step's buffers (threads 1..T-1), or the fused step's (every thread but
/// the owner), in thread order either way.
enum class Reduce { None, Phased, Fused };

template <class Law, bool Friction, bool Damped, bool Advance, Reduce From = Reduce::Phased>
[[gnu::always_inline]] inline void finishParticle(Simulation::State& s, const Coefficients& c,
                                                  std::size_t i, int threads, Diagnostics& d,
                                                  double& predicted, int owner = 0) {
  const std::size_t block = i / Simulation::State::kTouchBlock;
  if constexpr (From == Reduce::Phased) {
    for (int u = 1; u < threads; ++u) {
      const auto uu = static_cast<std::size_t>(u);
      if (!s.touchMask[uu][block]) continue;
      s.force[i] += s.threadForce[uu - 1][i];
      if constexpr (Friction) s.torque[i] += s.threadTorque[uu - 1][i];
    }
  } else if constexpr (From == Reduce::Fused) {
    for (int u = 0; u < threads; ++u) {
      const auto uu = static_cast<std::size_t>(u);
      if (u == owner || !s.fusedSchedule[uu].touchMask[block]) continue;
      s.force[i] += s.fusedForceBuffer(uu)[i];
      if constexpr (Friction) s.torque[i] += s.fusedTorqueBuffer(uu)[i];
    }
  }
  wallContacts<Law, Friction, Damped, Advance>(
      s, c, i, s.baseSpring.data(), s.cylinderSpring.data(),
      [&](schema::WallKind, const V3& nrm, double overlap, const V3&, const V3& fn,
          const V3& ft, double ratio) {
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
    s.vel[i] += (half * s.invMass[i]) * s.force[i];
    if constexpr (Friction) s.spin[i] += (half * s.invInertia[i]) * s.torque[i];
    const V3 next = s.vel[i] + (half * s.invMass[i]) * s.force[i];
    const V3 drift = (s.pos[i] + c.dt * next) - s.referencePos[i];
    predicted = std::max(predicted, dot(drift, drift));
  }
}

/// Phase 2, after every thread finished phase 1, for the mobile particles of thread t (the
/// closing half kick while the particle's force is in cache: one pass over the particles less).
template <class Law, bool Friction, bool Damped, bool Advance>
void finishPhaseT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const int threads = static_cast<int>(s.chunk.size()) - 1;
  Diagnostics& d = s.wallDiagnostics[static_cast<std::size_t>(t)];
  const auto [lo, hi] = s.mobileRange(t);
  double predicted = 0.0;
  for (std::size_t i = lo; i < hi; ++i) {
    finishParticle<Law, Friction, Damped, Advance>(s, c, i, threads, d, predicted);
  }
  s.threadPrediction[static_cast<std::size_t>(t)] = predicted;
}

/// One particle's opening half kick and drift, and its force cleared for the pair phase:
/// State::kickDrift's arithmetic, one particle at a time.
template <bool Friction>
[[gnu::always_inline]] inline void kickDriftParticle(Simulation::State& s, std::size_t i, double dt, double half) {
  s.vel[i] += (half * s.invMass[i]) * s.force[i];
  s.pos[i] += dt * s.vel[i];
  s.force[i] = V3{};
  if constexpr (Friction) {
    s.spin[i] += (half * s.invInertia[i]) * s.torque[i];
    s.torque[i] = V3{};
  }
}

/// kickDriftParticle over [lo, hi).
template <bool Friction>
[[gnu::noinline]] void kickDriftRange(Simulation::State& s, std::size_t lo, std::size_t hi) {
  const double dt = s.spec.dt, half = 0.5 * s.spec.dt;
  for (std::size_t i = lo; i < hi; ++i) kickDriftParticle<Friction>(s, i, dt, half);
}

/// finishParticle over [lo, hi) (a step); returns the largest predicted squared drift.
template <class Law, bool Friction, bool Damped>
[[gnu::noinline]] double finishRange(Simulation::State& s, const Coefficients& c, std::size_t lo,
                                     std::size_t hi, int threads, Diagnostics& result) {
  Diagnostics d = result;
  double predicted = 0.0;
  for (std::size_t i = lo; i < hi; ++i) {
    finishParticle<Law, Friction, Damped, true, Reduce::None>(s, c, i, threads, d, predicted);
  }
  result = d;
  return predicted;
}

/// The fused step's targets for thread t: its own particles (and, for thread 0, the frozen
/// ones) in the main arrays, the rest in its buffer.
Targets fusedTargets(Simulation::State& s, std::size_t t) {
  Targets to{s.force.data(), s.torque.data(), s.force.data(), s.torque.data()};
  if (s.threadForce.empty()) return to;  // one thread: it owns everything
  to.otherForce = s.fusedForceBuffer(t);
  to.otherTorque = s.fusedTorqueBuffer(t);
  to.ownLo = static_cast<std::uint32_t>(s.chunk[t]);
  to.ownSpan = static_cast<std::uint32_t>(s.chunk[t + 1] - s.chunk[t]);
  if (t == 0) to.frozenFrom = static_cast<std::int32_t>(s.nMobile);
  return to;
}

/// A step of thread t in one sweep over its rows (the fused step; see FusedSchedule): block by
/// block, the kick + drift runs just ahead of the rows that read the particles, and the
/// reduction + walls + closing kick just behind the last row that uses them, so each particle
/// is brought into cache once per step instead of once per pass. Each particle's arithmetic is
/// the phased step's, in the same order; only when it happens moves (bitwise the same result
/// at 1 and 2 threads). A step that rebuilds the list is never fused (the rebuild needs every
/// particle drifted). Part 1 of 3: the thread's buffer cleared where it writes, and its early
/// particles (those other threads' rows use) kicked and drifted.
template <bool Friction>
void fusedEarlyT(Simulation::State& s, int t) {
  const auto tt = static_cast<std::size_t>(t);
  const Simulation::State::FusedSchedule& plan = s.fusedSchedule[tt];
  const double dt = s.spec.dt, half = 0.5 * s.spec.dt;
  if (t == 0) {  // the frozen rows of the main arrays (their forces are never used)
    std::fill(s.force.begin() + static_cast<std::ptrdiff_t>(s.nMobile), s.force.end(), V3{});
    if constexpr (Friction) std::fill(s.torque.begin() + static_cast<std::ptrdiff_t>(s.nMobile), s.torque.end(), V3{});
  }
  if (!s.threadForce.empty()) {
    V3* force = s.fusedForceBuffer(tt);
    V3* torque = s.fusedTorqueBuffer(tt);
    for (const std::int32_t b : plan.touchBlocks) {
      const std::size_t lo = static_cast<std::size_t>(b) * Simulation::State::kTouchBlock;
      const std::size_t hi = std::min(s.nTotal, lo + Simulation::State::kTouchBlock);
      std::fill(force + lo, force + hi, V3{});
      if constexpr (Friction) std::fill(torque + lo, torque + hi, V3{});
    }
  }
  for (const std::int32_t i : plan.early) kickDriftParticle<Friction>(s, static_cast<std::size_t>(i), dt, half);
}

/// Part 2 of 3: the sweep (after every thread's part 1). Split: more than one thread (a
/// partner may be another thread's).
template <class Law, bool Friction, bool Damped, bool Split>
void fusedSweepT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const auto tt = static_cast<std::size_t>(t);
  const Simulation::State::FusedSchedule& plan = s.fusedSchedule[tt];
  const int threads = static_cast<int>(s.chunk.size()) - 1;
  const Targets to = fusedTargets(s, tt);
  Diagnostics& d = s.wallDiagnostics[tt];
  double predicted = 0.0;
  // kick + drift up to `drift`, skipping the early particles; finish up to `finish`, skipping
  // the deferred ones (both lists sorted)
  auto drift = static_cast<std::size_t>(s.chunk[tt]);
  auto finish = drift;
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
        predicted = std::max(predicted, finishRange<Law, Friction, Damped>(s, c, finish, stop, threads, d));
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

/// Part 3 of 3 (after every thread's sweep): the deferred particles, with the other threads'
/// buffers added.
template <class Law, bool Friction, bool Damped>
void fusedLateT(Simulation::State& s, int t) {
  const Coefficients c = coefficientsOf(s.spec);
  const auto tt = static_cast<std::size_t>(t);
  const int threads = static_cast<int>(s.chunk.size()) - 1;
  Diagnostics& d = s.wallDiagnostics[tt];
  double predicted = s.threadPrediction[tt];
  for (const std::int32_t i : s.fusedSchedule[tt].deferred) {
    finishParticle<Law, Friction, Damped, true, Reduce::Fused>(s, c, static_cast<std::size_t>(i),
                                                               threads, d, predicted, t);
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

}  // namespace

void Simulation::State::selectKernels() {
  if (spec.law == ContactLaw::Hooke) {
    selectFriction<HookeLaw>(*this);
  } else {
    selectFriction<HertzLaw>(*this);
  }
}

double Simulation::State::elasticEnergy() const {
  double e = 0.0;
  const bool hooke = spec.law == ContactLaw::Hooke;
  auto normal = [&](double overlap, double diameter) {
    return hooke ? HookeLaw::normalEnergy(spec.kn, overlap, diameter)
                 : HertzLaw::normalEnergy(spec.kn, overlap, diameter);
  };
  auto tangential = [&](const V3& spring, double overlap, double diameter) {
    const double f = hooke ? 1.0 : HertzLaw::factor(overlap, diameter);
    return 0.5 * f * spec.kt * dot(spring, spring);
  };
  for (std::size_t i = 0; i < nTotal; ++i) {
    for (std::int32_t k = list.start[i]; k < list.start[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(list.j[static_cast<std::size_t>(k)]);
      const V3 d = pos[i] - pos[j] + shiftTable[list.shift[static_cast<std::size_t>(k)]];
      const double radsum = radius[i] + radius[j];
      const double r = std::sqrt(dot(d, d));
      if (r >= radsum) continue;
      e += normal(radsum - r, radsum);
      if (spec.mu > 0.0) e += tangential(list.spring[static_cast<std::size_t>(k)], radsum - r, radsum);
    }
  }
  for (std::size_t i = 0; i < nMobile; ++i) {
    if (baseWall && pos[i].z - baseZ < radius[i]) {
      const double overlap = radius[i] - (pos[i].z - baseZ);
      e += normal(overlap, 2.0 * radius[i]);
      if (spec.mu > 0.0) e += tangential(baseSpring[i], overlap, 2.0 * radius[i]);
    }
    if (cylinderWall) {
      const double rho = std::sqrt(pos[i].x * pos[i].x + pos[i].y * pos[i].y);
      const double overlap = rho + radius[i] - cylinderRadius;
      if (overlap > 0.0) {
        e += normal(overlap, 2.0 * radius[i]);
        if (spec.mu > 0.0) e += tangential(cylinderSpring[i], overlap, 2.0 * radius[i]);
      }
    }
  }
  return e;
}

}  // namespace granular::engine
