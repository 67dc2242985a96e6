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
    for (std::int32_t i = chunk[t]; i < chunk[t + 1]; ++i) firstUser[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(t);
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
      for (std::int32_t k = list.start[static_cast<std::size_t>(r)]; k < list.start[static_cast<std::size_t>(r) + 1]; ++k) {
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
        for (std::int32_t k = list.start[static_cast<std::size_t>(r)]; k < list.start[static_cast<std::size_t>(r) + 1]; ++k) {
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
    plan.kicks.assign(early.begin() + static_cast<std::ptrdiff_t>(early.size() * t / threads),
                      early.begin() + static_cast<std::ptrdiff_t>(early.size() * (t + 1) / threads));
    plan.finishes.assign(deferred.begin() + static_cast<std::ptrdiff_t>(deferred.size() * t / threads),
                         deferred.begin() + static_cast<std::ptrdiff_t>(deferred.size() * (t + 1) / threads));
    for (const std::int32_t i : plan.finishes) finisher[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(t);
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

}  // namespace

void Simulation::State::buildNeighbours() {
  predictionStep = -1;
  wrapPositions();
  const double cutoff = 2.0 * maxRadius + spec.skin;

  // the grid: periodic axes are split evenly, open axes span the particles
  std::array<int, 3> cells{};
  std::array<double, 3> origin{}, size{};
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::max());
  hi.fill(std::numeric_limits<double>::lowest());
  for (std::size_t i = 0; i < nTotal; ++i) {
    const double c[3] = {pos[i].x, pos[i].y, pos[i].z};
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  double scale = 1.0;
  const double maxCells = std::max<double>(4096.0, 8.0 * static_cast<double>(nTotal));
  for (;;) {
    double total = 1.0;
    for (std::size_t a = 0; a < 3; ++a) {
      if (periodic[a]) {
        // at least 3 cells so that the half stencil never meets the same cell twice
        cells[a] = std::max(3, static_cast<int>(std::floor(length[a] / (cutoff * scale))));
        size[a] = length[a] / cells[a];
        origin[a] = 0.0;
      } else {
        size[a] = cutoff * scale;
        origin[a] = lo[a] - 1e-9;
        cells[a] = std::max(1, static_cast<int>(std::floor((hi[a] - origin[a]) / size[a])) + 1);
      }
      total *= cells[a];
    }
    if (total <= maxCells) break;
    scale *= 1.25;
  }
  const std::size_t cellCount = static_cast<std::size_t>(cells[0]) * cells[1] * cells[2];
  // cell order: the axis with the most cells varies slowest (z on a tie), so that a cell's
  // forward neighbours are at most a slab of the shortest extent away in memory, not a whole
  // layer of a wide base
  std::array<int, 3> axis{0, 1, 2};  // fast, middle, slow
  if (cells[0] > cells[2] && cells[0] >= cells[1]) {
    axis = {2, 1, 0};
  } else if (cells[1] > cells[2] && cells[1] > cells[0]) {
    axis = {2, 0, 1};
  }
  auto cellIndex = [&](const int* idx) {
    return idx[axis[0]] + cells[axis[0]] * (idx[axis[1]] + cells[axis[1]] * idx[axis[2]]);
  };

  // counting sort of particles into cells (stable: deterministic order)
  std::vector<std::int32_t> cellOf(nTotal);
  std::vector<std::int32_t> cellStart(cellCount + 1, 0);
  for (std::size_t i = 0; i < nTotal; ++i) {
    const double c[3] = {pos[i].x, pos[i].y, pos[i].z};
    int idx[3];
    for (std::size_t a = 0; a < 3; ++a) {
      idx[a] = static_cast<int>(std::floor((c[a] - origin[a]) / size[a]));
      idx[a] = std::clamp(idx[a], 0, cells[a] - 1);
    }
    cellOf[i] = cellIndex(idx);
    ++cellStart[static_cast<std::size_t>(cellOf[i]) + 1];
  }
  for (std::size_t c = 0; c < cellCount; ++c) cellStart[c + 1] += cellStart[c];
  std::vector<std::int32_t> cellParticles(nTotal);
  {
    std::vector<std::int32_t> fillPos(cellStart.begin(), cellStart.end() - 1);
    for (std::size_t i = 0; i < nTotal; ++i) {
      cellParticles[static_cast<std::size_t>(fillPos[static_cast<std::size_t>(cellOf[i])]++)] =
          static_cast<std::int32_t>(i);
    }
  }

  // every sortEvery builds, renumber the particles in cell order, so that neighbours are near
  // in memory (the frozen ones among themselves, after the mobile ones)
  if (spec.sortEvery > 0 && builds % spec.sortEvery == 0) {
    std::vector<std::int32_t> newToOld;
    newToOld.reserve(nTotal);
    for (const std::int32_t k : cellParticles) {
      if (static_cast<std::size_t>(k) < nMobile) newToOld.push_back(k);
    }
    for (const std::int32_t k : cellParticles) {
      if (static_cast<std::size_t>(k) >= nMobile) newToOld.push_back(k);
    }
    std::vector<std::int32_t> oldToNew(nTotal);
    for (std::size_t a = 0; a < nTotal; ++a) {
      oldToNew[static_cast<std::size_t>(newToOld[a])] = static_cast<std::int32_t>(a);
    }
    auto permute = [&](auto& v) {
      auto copy = v;
      for (std::size_t a = 0; a < v.size(); ++a) v[a] = copy[static_cast<std::size_t>(newToOld[a])];
    };
    permute(pos), permute(vel), permute(spin), permute(force), permute(torque);
    permute(radius), permute(mass), permute(invMass), permute(invInertia), permute(tag);
    permute(baseSpring), permute(cylinderSpring), permute(settle.snapshot);
    for (std::size_t a = 0; a < nTotal; ++a) index[static_cast<std::size_t>(tag[a])] = static_cast<std::int32_t>(a);
    permute(cellOf);
    for (std::int32_t& k : cellParticles) k = oldToNew[static_cast<std::size_t>(k)];
    // the previous list in the new numbering, so that springs are found again below
    if (!list.start.empty()) {
      NeighbourList renumbered;
      renumbered.start.assign(nTotal + 1, 0);
      for (std::size_t a = 0; a < nTotal; ++a) {
        const auto o = static_cast<std::size_t>(newToOld[a]);
        for (std::int32_t k = list.start[o]; k < list.start[o + 1]; ++k) {
          renumbered.j.push_back(oldToNew[static_cast<std::size_t>(list.j[static_cast<std::size_t>(k)])]);
          renumbered.shift.push_back(list.shift[static_cast<std::size_t>(k)]);
          renumbered.spring.push_back(list.spring[static_cast<std::size_t>(k)]);
        }
        renumbered.start[a + 1] = static_cast<std::int32_t>(renumbered.j.size());
      }
      list = std::move(renumbered);
    }
  }

  // the half stencil: self + 13 neighbours with a positive lexicographic offset
  struct Offset {
    int x, y, z;
  };
  std::vector<Offset> stencil;
  for (int os = -1; os <= 1; ++os)
    for (int om = -1; om <= 1; ++om)
      for (int of = -1; of <= 1; ++of)
        if (os > 0 || (os == 0 && (om > 0 || (om == 0 && of > 0)))) {
          int o[3];
          o[axis[0]] = of;
          o[axis[1]] = om;
          o[axis[2]] = os;
          stencil.push_back({o[0], o[1], o[2]});
        }

  NeighbourList old = std::move(list);
  const bool carry = !old.start.empty() && spec.mu > 0.0;
  list = NeighbourList{};
  list.start.assign(nTotal + 1, 0);
  list.j.reserve(old.j.size() + nTotal);
  list.shift.reserve(old.j.size() + nTotal);
  const double cut2 = cutoff * cutoff;

  auto consider = [&](std::size_t i, std::int32_t j, int shiftCode) {
    if (i >= nMobile && static_cast<std::size_t>(j) >= nMobile) return;  // frozen-frozen
    const V3 d = pos[i] - pos[static_cast<std::size_t>(j)] + shiftTable[static_cast<std::size_t>(shiftCode)];
    if (dot(d, d) >= cut2) return;
    list.j.push_back(j);
    list.shift.push_back(static_cast<std::uint8_t>(shiftCode));
  };
  // a pair of a mobile and a frozen particle is always in the mobile particle's row (frozen
  // rows are empty): each thread then handles the base under its own particles
  std::vector<std::uint8_t> cellHasFrozen(cellCount, 0);
  for (std::size_t i = nMobile; i < nTotal; ++i) cellHasFrozen[static_cast<std::size_t>(cellOf[i])] = 1;
  // the neighbour cell at offset o of cell ci, with the shift code of its periodic image
  auto neighbourCell = [&](const int* ci, const Offset& o, std::size_t& cc, int& shiftCode) {
    int idx[3] = {ci[0] + o.x, ci[1] + o.y, ci[2] + o.z};
    int sh[3] = {0, 0, 0};
    for (std::size_t a = 0; a < 3; ++a) {
      if (idx[a] >= 0 && idx[a] < cells[a]) continue;
      if (!periodic[a]) return false;
      if (idx[a] < 0) {
        idx[a] += cells[a];
        sh[a] = 1;  // the partner's image is x_j - L: d = x_i - x_j + L
      } else {
        idx[a] -= cells[a];
        sh[a] = -1;
      }
    }
    cc = static_cast<std::size_t>(cellIndex(idx));
    shiftCode = (sh[0] + 1) + 3 * (sh[1] + 1) + 9 * (sh[2] + 1);
    return true;
  };
  for (std::size_t i = 0; i < nTotal; ++i) {
    if (i >= nMobile) {
      list.start[i + 1] = static_cast<std::int32_t>(list.j.size());
      continue;
    }
    const int c = cellOf[i];
    int ci[3];
    ci[axis[0]] = c % cells[axis[0]];
    ci[axis[1]] = (c / cells[axis[0]]) % cells[axis[1]];
    ci[axis[2]] = c / (cells[axis[0]] * cells[axis[1]]);
    // same cell: mobile partners later in the cell's order, frozen ones anywhere in it
    const auto self = static_cast<std::size_t>(c);
    bool after = false;
    for (std::int32_t k = cellStart[self]; k < cellStart[self + 1]; ++k) {
      const std::int32_t j = cellParticles[static_cast<std::size_t>(k)];
      if (static_cast<std::size_t>(j) == i) {
        after = true;
      } else if (after || static_cast<std::size_t>(j) >= nMobile) {
        consider(i, j, 13);
      }
    }
    for (const Offset& o : stencil) {
      std::size_t cc = 0;
      int shiftCode = 13;
      // the forward half: every partner
      if (neighbourCell(ci, o, cc, shiftCode)) {
        for (std::int32_t k = cellStart[cc]; k < cellStart[cc + 1]; ++k) {
          consider(i, cellParticles[static_cast<std::size_t>(k)], shiftCode);
        }
      }
      // the backward half: frozen partners only (their rows are empty)
      if (nTotal > nMobile && neighbourCell(ci, Offset{-o.x, -o.y, -o.z}, cc, shiftCode) &&
          cellHasFrozen[cc]) {
        for (std::int32_t k = cellStart[cc]; k < cellStart[cc + 1]; ++k) {
          const std::int32_t j = cellParticles[static_cast<std::size_t>(k)];
          if (static_cast<std::size_t>(j) >= nMobile) consider(i, j, shiftCode);
        }
      }
    }
    list.start[i + 1] = static_cast<std::int32_t>(list.j.size());
  }

  // carry the springs over by identity
  list.spring.assign(list.j.size(), V3{});
  if (carry) {
    for (std::size_t i = 0; i < nTotal; ++i) {
      for (std::int32_t k = list.start[i]; k < list.start[i + 1]; ++k) {
        V3 spring;
        if (previousSpring(old, static_cast<std::int32_t>(i), list.j[static_cast<std::size_t>(k)], spring)) {
          list.spring[static_cast<std::size_t>(k)] = spring;
        }
      }
    }
  }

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
