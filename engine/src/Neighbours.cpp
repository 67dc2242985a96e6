// Cells + Verlet list (O(N)): particles are binned into cells no smaller than the list cutoff
// 2 r_max + skin; each cell is paired with itself and 13 of its 26 neighbours (a half
// stencil), so every pair appears once; a pair of a mobile and a frozen particle is in the
// mobile particle's row (the frozen rows are empty), found through the full stencil. Springs
// are carried over from the previous list by particle identity, so contact history survives
// rebuilds and periodic wraps.

#include <algorithm>
#include <cmath>
#include <limits>

#include "State.hpp"

namespace granular::engine {

void Simulation::State::computeFusedSchedule() {
  const auto threads = static_cast<std::size_t>(chunk.size()) - 1;
  fusedSchedule.assign(threads, {});
  fusedFlag.assign(nMobile, 0);
  firstUser.assign(nMobile, 0);
  for (std::size_t t = 0; t < threads; ++t) {
    for (std::int32_t i = chunk[t]; i < chunk[t + 1]; ++i)
      firstUser[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(t);
  }
  // the last row of its own thread that uses each mobile particle (its own row, or a row that
  // has it as a partner); a particle another thread's rows use too is shared: drifted early,
  // summed in place by the first thread that uses it and logged by the later ones, finished
  // late (SharedEntry)
  std::vector<std::int32_t> lastUse(nMobile);
  for (std::size_t i = 0; i < nMobile; ++i) lastUse[i] = static_cast<std::int32_t>(i);
  for (std::size_t t = 0; t < threads; ++t) {
    const std::int32_t a = chunk[t], b = chunk[t + 1];
    for (std::int32_t r = a; r < b; ++r) {
      for (std::int32_t k = list.start[static_cast<std::size_t>(r)];
           k < list.start[static_cast<std::size_t>(r) + 1]; ++k) {
        const std::int32_t j = list.j[static_cast<std::size_t>(k)];
        const auto jj = static_cast<std::size_t>(j);
        if (j >= a && j < b) {
          lastUse[jj] = std::max(lastUse[jj], r);
        } else if (jj < nMobile) {  // another thread's particle
          fusedFlag[jj] |= kFusedEarly | kFusedDeferred;
          firstUser[jj] = std::min(firstUser[jj], static_cast<std::int32_t>(t));
        }
      }
    }
  }
  // a particle used more than a few blocks after its own row waits for the end of the sweep
  // too (across the periodic wrap of the slowest axis: the first slab's partners in the last)
  const std::int32_t patience = 4 * kFusedBlockRows;
  for (std::size_t t = 0; t < threads; ++t) {
    FusedSchedule& plan = fusedSchedule[t];
    const std::int32_t a = chunk[t], b = chunk[t + 1];
    for (std::int32_t i = a; i < b; ++i) {
      std::uint8_t& f = fusedFlag[static_cast<std::size_t>(i)];
      if (lastUse[static_cast<std::size_t>(i)] - i > patience) f |= kFusedDeferred;
      if (f & kFusedEarly) plan.early.push_back(i);
      if (f & kFusedDeferred) plan.deferred.push_back(i);
    }
    std::int32_t reach = a;  // one past the largest own partner of the rows so far
    std::int32_t finish = a;
    plan.blockRow.push_back(a);
    for (std::int32_t r0 = a; r0 < b; r0 += kFusedBlockRows) {
      const std::int32_t r1 = std::min(b, r0 + kFusedBlockRows);
      for (std::int32_t r = r0; r < r1; ++r) {
        reach = std::max(reach, r + 1);
        for (std::int32_t k = list.start[static_cast<std::size_t>(r)];
             k < list.start[static_cast<std::size_t>(r) + 1]; ++k) {
          const std::int32_t j = list.j[static_cast<std::size_t>(k)];
          if (j >= a && j < b) reach = std::max(reach, j + 1);
        }
      }
      while (finish < b && ((fusedFlag[static_cast<std::size_t>(finish)] & kFusedDeferred) ||
                            lastUse[static_cast<std::size_t>(finish)] < r1)) {
        ++finish;
      }
      plan.blockRow.push_back(r1);
      plan.driftEnd.push_back(reach);
      plan.finishEnd.push_back(finish);
    }
  }
  // the early and deferred particles of all threads, dealt out evenly in index order
  std::vector<std::int32_t> early, deferred;
  for (const FusedSchedule& plan : fusedSchedule) {
    early.insert(early.end(), plan.early.begin(), plan.early.end());
    deferred.insert(deferred.end(), plan.deferred.begin(), plan.deferred.end());
  }
  finisher.assign(nMobile, -1);
  for (std::size_t t = 0; t < threads; ++t) {
    FusedSchedule& plan = fusedSchedule[t];
    plan.kicks.assign(
        early.begin() + static_cast<std::ptrdiff_t>(early.size() * t / threads),
        early.begin() + static_cast<std::ptrdiff_t>(early.size() * (t + 1) / threads));
    plan.finishes.assign(
        deferred.begin() + static_cast<std::ptrdiff_t>(deferred.size() * t / threads),
        deferred.begin() + static_cast<std::ptrdiff_t>(deferred.size() * (t + 1) / threads));
    for (const std::int32_t i : plan.finishes)
      finisher[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(t);
  }
}

void Simulation::State::rebuildRowCosts() {
  rowCostPrefix.assign(nMobile + 1, 0.0);
  for (std::size_t i = 0; i < nMobile; ++i) {
    double c = 1.0;
    for (std::int32_t k = list.start[i]; k < list.start[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(list.j[static_cast<std::size_t>(k)]);
      const V3 d = pos[i] - pos[j] + shiftTable[list.shift[static_cast<std::size_t>(k)]];
      const double rs = radius[i] + radius[j];
      c += dot(d, d) < rs * rs ? 2.0 : 1.0;
    }
    rowCostPrefix[i + 1] = rowCostPrefix[i] + c;
  }
}

void Simulation::State::splitRows(const std::vector<double>& share) {
  const std::size_t threads = share.size();
  chunk.assign(threads + 1, 0);
  chunk[threads] = static_cast<std::int32_t>(nMobile);
  double sum = 0.0;
  for (const double x : share) sum += x;
  const double total = rowCostPrefix.empty() ? 0.0 : rowCostPrefix.back();
  std::size_t row = 0;
  double before = 0.0;
  for (std::size_t t = 1; t < threads; ++t) {
    before += share[t - 1];
    const double target = total * before / sum;
    while (row < nMobile && rowCostPrefix[row] < target) ++row;
    chunk[t] = static_cast<std::int32_t>(row);
  }
}

void Simulation::State::rebalanceRows() {
  stepsSinceRebalance = 0;
  const std::size_t threads = threadClock.size();
  if (threads < 2) return;
  double slowest = 0.0, mean = 0.0;
  for (const ThreadClock& c : threadClock) {
    slowest = std::max(slowest, c.seconds);
    mean += c.seconds / static_cast<double>(threads);
  }
  // each thread's speed (cost of its rows per second, smoothed over the windows: a moment's
  // hiccup moves the split a little) sets its share of the next split
  std::vector<double> share(threads);
  bool measured = true;
  for (std::size_t t = 0; t < threads; ++t) {
    ThreadClock& c = threadClock[t];
    const double cost = rowCostPrefix[static_cast<std::size_t>(chunk[t + 1])] -
                        rowCostPrefix[static_cast<std::size_t>(chunk[t])];
    if (c.seconds > 0.0 && cost > 0.0) {
      const double speed = cost / c.seconds;
      c.speed = c.speed > 0.0 ? 0.7 * c.speed + 0.3 * speed : speed;
    }
    c.seconds = 0.0;
    share[t] = c.speed;
    measured = measured && c.speed > 0.0;
  }
  if (!measured || mean <= 0.0 || slowest < 1.02 * mean) return;  // balanced enough: keep the plan
  splitRows(share);
  computeFusedSchedule();
}

void Simulation::State::wrapPositions() {
  for (std::size_t i = 0; i < nTotal; ++i) {
    double* c[3] = {&pos[i].x, &pos[i].y, &pos[i].z};
    for (std::size_t a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const double l = length[a];
      if (*c[a] < 0.0 || *c[a] >= l) {
        *c[a] -= l * std::floor(*c[a] / l);
        if (*c[a] >= l) *c[a] -= l;  // -tiny + l rounds to l
      }
    }
  }
}

V3 Simulation::State::minimumImage(V3 d) const {
  double* c[3] = {&d.x, &d.y, &d.z};
  for (std::size_t a = 0; a < 3; ++a) {
    if (periodic[a]) *c[a] -= length[a] * std::round(*c[a] / length[a]);
  }
  return d;
}

namespace {

/// Finds the spring of pair (i, j) in the previous list, as seen from i.
bool previousSpring(const NeighbourList& old, std::int32_t i, std::int32_t j, V3& spring) {
  for (std::int32_t k = old.start[static_cast<std::size_t>(i)];
       k < old.start[static_cast<std::size_t>(i) + 1]; ++k) {
    if (old.j[static_cast<std::size_t>(k)] == j) {
      spring = old.spring[static_cast<std::size_t>(k)];
      return true;
    }
  }
  for (std::int32_t k = old.start[static_cast<std::size_t>(j)];
       k < old.start[static_cast<std::size_t>(j) + 1]; ++k) {
    if (old.j[static_cast<std::size_t>(k)] == i) {
      const V3 s = old.spring[static_cast<std::size_t>(k)];
      spring = {-s.x, -s.y, -s.z};
      return true;
    }
  }
  return false;
}

/// The cell grid of a build: periodic axes split evenly into cells of at least the cutoff,
/// open axes spanning the particles; cells numbered with the axis of most cells varying
/// slowest (z on a tie), so that a cell's forward neighbours are at most a slab of the
/// shortest extent away in memory, not a whole layer of a wide base.
struct CellGrid {
  std::array<int, 3> cells{};
  std::array<double, 3> origin{}, size{};
  std::array<int, 3> axis{0, 1, 2};  ///< fast, middle, slow
  std::size_t count = 0;
  std::vector<std::int32_t> cellOf;  ///< per particle
  std::vector<std::int32_t>
      cellStart;  ///< cell c holds cellParticles[cellStart[c], cellStart[c+1])
  std::vector<std::int32_t> cellParticles;  ///< particles by cell, stable within a cell

  int index(const int* idx) const {
    return idx[axis[0]] + cells[axis[0]] * (idx[axis[1]] + cells[axis[1]] * idx[axis[2]]);
  }
  void coordinates(int c, int* ci) const {
    ci[axis[0]] = c % cells[axis[0]];
    ci[axis[1]] = (c / cells[axis[0]]) % cells[axis[1]];
    ci[axis[2]] = c / (cells[axis[0]] * cells[axis[1]]);
  }
};

/// The grid's cells, sizes and numbering for the particles' current extent (no more than
/// max(4096, 8 N) cells: the cell size grows by 1.25 until they fit).
CellGrid makeGrid(const Simulation::State& s, double cutoff) {
  CellGrid g;
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::max());
  hi.fill(std::numeric_limits<double>::lowest());
  for (std::size_t i = 0; i < s.nTotal; ++i) {
    const double c[3] = {s.pos[i].x, s.pos[i].y, s.pos[i].z};
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  double scale = 1.0;
  const double maxCells = std::max<double>(4096.0, 8.0 * static_cast<double>(s.nTotal));
  for (;;) {
    double total = 1.0;
    for (std::size_t a = 0; a < 3; ++a) {
      if (s.periodic[a]) {
        // at least 3 cells so that the half stencil never meets the same cell twice
        g.cells[a] = std::max(3, static_cast<int>(std::floor(s.length[a] / (cutoff * scale))));
        g.size[a] = s.length[a] / g.cells[a];
        g.origin[a] = 0.0;
      } else {
        g.size[a] = cutoff * scale;
        g.origin[a] = lo[a] - 1e-9;
        g.cells[a] =
            std::max(1, static_cast<int>(std::floor((hi[a] - g.origin[a]) / g.size[a])) + 1);
      }
      total *= g.cells[a];
    }
    if (total <= maxCells) break;
    scale *= 1.25;
  }
  g.count = static_cast<std::size_t>(g.cells[0]) * g.cells[1] * g.cells[2];
  if (g.cells[0] > g.cells[2] && g.cells[0] >= g.cells[1]) {
    g.axis = {2, 1, 0};
  } else if (g.cells[1] > g.cells[2] && g.cells[1] > g.cells[0]) {
    g.axis = {2, 0, 1};
  }
  return g;
}

/// Counting sort of the particles into the grid's cells (stable: a deterministic order).
void sortIntoCells(CellGrid& g, const std::vector<V3>& pos) {
  const std::size_t n = pos.size();
  g.cellOf.assign(n, 0);
  g.cellStart.assign(g.count + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double c[3] = {pos[i].x, pos[i].y, pos[i].z};
    int idx[3];
    for (std::size_t a = 0; a < 3; ++a) {
      idx[a] = static_cast<int>(std::floor((c[a] - g.origin[a]) / g.size[a]));
      idx[a] = std::clamp(idx[a], 0, g.cells[a] - 1);
    }
    g.cellOf[i] = g.index(idx);
    ++g.cellStart[static_cast<std::size_t>(g.cellOf[i]) + 1];
  }
  for (std::size_t c = 0; c < g.count; ++c) g.cellStart[c + 1] += g.cellStart[c];
  g.cellParticles.assign(n, 0);
  std::vector<std::int32_t> fillPos(g.cellStart.begin(), g.cellStart.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    g.cellParticles[static_cast<std::size_t>(fillPos[static_cast<std::size_t>(g.cellOf[i])]++)] =
        static_cast<std::int32_t>(i);
  }
}

/// `list` with its rows and partners in a new numbering (newToOld and its inverse oldToNew).
NeighbourList renumberedList(const NeighbourList& list, const std::vector<std::int32_t>& newToOld,
                             const std::vector<std::int32_t>& oldToNew) {
  NeighbourList renumbered;
  const std::size_t n = newToOld.size();
  renumbered.start.assign(n + 1, 0);
  for (std::size_t a = 0; a < n; ++a) {
    const auto o = static_cast<std::size_t>(newToOld[a]);
    for (std::int32_t k = list.start[o]; k < list.start[o + 1]; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      renumbered.j.push_back(oldToNew[static_cast<std::size_t>(list.j[kk])]);
      renumbered.shift.push_back(list.shift[kk]);
      renumbered.spring.push_back(list.spring[kk]);
    }
    renumbered.start[a + 1] = static_cast<std::int32_t>(renumbered.j.size());
  }
  return renumbered;
}

/// Renumbers the particles in cell order, so that neighbours are near in memory (the frozen
/// ones among themselves, after the mobile ones): every per-particle array, the grid and the
/// previous list (so that the springs are found again).
void renumberInCellOrder(Simulation::State& s, CellGrid& g) {
  std::vector<std::int32_t> newToOld;
  newToOld.reserve(s.nTotal);
  for (const std::int32_t k : g.cellParticles) {
    if (static_cast<std::size_t>(k) < s.nMobile) newToOld.push_back(k);
  }
  for (const std::int32_t k : g.cellParticles) {
    if (static_cast<std::size_t>(k) >= s.nMobile) newToOld.push_back(k);
  }
  std::vector<std::int32_t> oldToNew(s.nTotal);
  for (std::size_t a = 0; a < s.nTotal; ++a) {
    oldToNew[static_cast<std::size_t>(newToOld[a])] = static_cast<std::int32_t>(a);
  }
  auto permute = [&](auto& v) {
    auto copy = v;
    for (std::size_t a = 0; a < v.size(); ++a) v[a] = copy[static_cast<std::size_t>(newToOld[a])];
  };
  permute(s.pos), permute(s.vel), permute(s.spin), permute(s.force), permute(s.torque);
  permute(s.radius), permute(s.mass), permute(s.invMass), permute(s.invInertia), permute(s.tag);
  permute(s.baseSpring), permute(s.cylinderSpring), permute(s.settle.snapshot);
  for (std::size_t a = 0; a < s.nTotal; ++a) {
    s.index[static_cast<std::size_t>(s.tag[a])] = static_cast<std::int32_t>(a);
  }
  permute(g.cellOf);
  for (std::int32_t& k : g.cellParticles) k = oldToNew[static_cast<std::size_t>(k)];
  if (!s.list.start.empty()) s.list = renumberedList(s.list, newToOld, oldToNew);
}

/// A cell offset of the stencil.
struct Offset {
  int x, y, z;
};

/// The half stencil: the 13 neighbour cells with a positive lexicographic offset in the grid's
/// numbering (slow, middle, fast).
std::vector<Offset> halfStencil(const CellGrid& g) {
  std::vector<Offset> stencil;
  for (int os = -1; os <= 1; ++os)
    for (int om = -1; om <= 1; ++om)
      for (int of = -1; of <= 1; ++of)
        if (os > 0 || (os == 0 && (om > 0 || (om == 0 && of > 0)))) {
          int o[3];
          o[g.axis[0]] = of;
          o[g.axis[1]] = om;
          o[g.axis[2]] = os;
          stencil.push_back({o[0], o[1], o[2]});
        }
  return stencil;
}

/// Finds the pairs within the cutoff, row by row, into a fresh list (springs not yet set).
/// A pair of a mobile and a frozen particle is always in the mobile particle's row (frozen
/// rows are empty): each thread then handles the base under its own particles.
class PairFinder {
 public:
  PairFinder(const Simulation::State& s, const CellGrid& g, double cutoff)
      : m_s(s),
        m_g(g),
        m_cut2(cutoff * cutoff),
        m_stencil(halfStencil(g)),
        m_cellHasFrozen(g.count, 0) {
    for (std::size_t i = s.nMobile; i < s.nTotal; ++i) {
      m_cellHasFrozen[static_cast<std::size_t>(g.cellOf[i])] = 1;
    }
  }

  NeighbourList find(std::size_t reserve) {
    m_list.start.assign(m_s.nTotal + 1, 0);
    m_list.j.reserve(reserve);
    m_list.shift.reserve(reserve);
    for (std::size_t i = 0; i < m_s.nTotal; ++i) {
      if (i < m_s.nMobile) addRow(i);
      m_list.start[i + 1] = static_cast<std::int32_t>(m_list.j.size());
    }
    return std::move(m_list);
  }

 private:
  /// The pairs of mobile particle i: its own cell, the forward half of the stencil (every
  /// partner) and the backward half (frozen partners only, their rows being empty).
  void addRow(std::size_t i) {
    const int c = m_g.cellOf[i];
    int ci[3];
    m_g.coordinates(c, ci);
    // same cell: mobile partners later in the cell's order, frozen ones anywhere in it
    const auto self = static_cast<std::size_t>(c);
    bool after = false;
    for (std::int32_t k = m_g.cellStart[self]; k < m_g.cellStart[self + 1]; ++k) {
      const std::int32_t j = m_g.cellParticles[static_cast<std::size_t>(k)];
      if (static_cast<std::size_t>(j) == i) {
        after = true;
      } else if (after || static_cast<std::size_t>(j) >= m_s.nMobile) {
        consider(i, j, 13);
      }
    }
    const bool anyFrozen = m_s.nTotal > m_s.nMobile;
    for (const Offset& o : m_stencil) {
      std::size_t cc = 0;
      int shiftCode = 13;
      if (neighbourCell(ci, o, cc, shiftCode)) {
        for (std::int32_t k = m_g.cellStart[cc]; k < m_g.cellStart[cc + 1]; ++k) {
          consider(i, m_g.cellParticles[static_cast<std::size_t>(k)], shiftCode);
        }
      }
      if (anyFrozen && neighbourCell(ci, Offset{-o.x, -o.y, -o.z}, cc, shiftCode) &&
          m_cellHasFrozen[cc]) {
        for (std::int32_t k = m_g.cellStart[cc]; k < m_g.cellStart[cc + 1]; ++k) {
          const std::int32_t j = m_g.cellParticles[static_cast<std::size_t>(k)];
          if (static_cast<std::size_t>(j) >= m_s.nMobile) consider(i, j, shiftCode);
        }
      }
    }
  }

  /// Appends (i, j) with its periodic image if within the cutoff (never frozen-frozen).
  void consider(std::size_t i, std::int32_t j, int shiftCode) {
    if (i >= m_s.nMobile && static_cast<std::size_t>(j) >= m_s.nMobile) return;
    const V3 d = m_s.pos[i] - m_s.pos[static_cast<std::size_t>(j)] +
                 m_s.shiftTable[static_cast<std::size_t>(shiftCode)];
    if (dot(d, d) >= m_cut2) return;
    m_list.j.push_back(j);
    m_list.shift.push_back(static_cast<std::uint8_t>(shiftCode));
  }

  /// The neighbour cell cc at offset o of cell ci, with the shift code of its periodic image;
  /// false past an open boundary.
  bool neighbourCell(const int* ci, const Offset& o, std::size_t& cc, int& shiftCode) const {
    int idx[3] = {ci[0] + o.x, ci[1] + o.y, ci[2] + o.z};
    int sh[3] = {0, 0, 0};
    for (std::size_t a = 0; a < 3; ++a) {
      if (idx[a] >= 0 && idx[a] < m_g.cells[a]) continue;
      if (!m_s.periodic[a]) return false;
      if (idx[a] < 0) {
        idx[a] += m_g.cells[a];
        sh[a] = 1;  // the partner's image is x_j - L: d = x_i - x_j + L
      } else {
        idx[a] -= m_g.cells[a];
        sh[a] = -1;
      }
    }
    cc = static_cast<std::size_t>(m_g.index(idx));
    shiftCode = (sh[0] + 1) + 3 * (sh[1] + 1) + 9 * (sh[2] + 1);
    return true;
  }

  const Simulation::State& m_s;
  const CellGrid& m_g;
  double m_cut2;
  std::vector<Offset> m_stencil;
  std::vector<std::uint8_t> m_cellHasFrozen;
  NeighbourList m_list;
};

/// The springs of `list` carried over from `old` by particle identity.
void carrySprings(NeighbourList& list, const NeighbourList& old) {
  for (std::size_t i = 0; i + 1 < list.start.size(); ++i) {
    for (std::int32_t k = list.start[i]; k < list.start[i + 1]; ++k) {
      V3 spring;
      if (previousSpring(old, static_cast<std::int32_t>(i), list.j[static_cast<std::size_t>(k)],
                         spring)) {
        list.spring[static_cast<std::size_t>(k)] = spring;
      }
    }
  }
}

}  // namespace

void Simulation::State::buildNeighbours() {
  predictionStep = -1;
  wrapPositions();
  const double cutoff = 2.0 * maxRadius + spec.skin;
  CellGrid grid = makeGrid(*this, cutoff);
  sortIntoCells(grid, pos);
  if (spec.sortEvery > 0 && builds % spec.sortEvery == 0) renumberInCellOrder(*this, grid);

  NeighbourList old = std::move(list);
  list = PairFinder(*this, grid, cutoff).find(old.j.size() + nTotal);
  list.spring.assign(list.j.size(), V3{});
  if (!old.start.empty() && spec.mu > 0.0) carrySprings(list, old);

  // split the threads' rows by their cost: a row, each pair (the sweep) and each touching
  // pair once more (gather, contact law, write-back), as the list finds them now; later
  // rebalanceRows moves the split by the threads' measured speed (no result depends on it)
  const auto threads = static_cast<std::size_t>(std::max(1, spec.threads));
  rebuildRowCosts();
  splitRows(std::vector<double>(threads, 1.0));
  for (ThreadClock& c : threadClock) c.seconds = 0.0;  // the speeds carry over
  stepsSinceRebalance = 0;
  ensureThreadScratch();
  computeFusedSchedule();

  referencePos = pos;
  ++builds;
}

}  // namespace granular::engine
