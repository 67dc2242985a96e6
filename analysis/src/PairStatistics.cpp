#include "granular/analysis/PairStatistics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace granular::analysis {
namespace {

/// Per-thread pair histograms.
struct PairHistogram {
  std::vector<std::uint64_t> pairs;
  std::vector<double> normal;
  std::vector<double> tangential;
  explicit PairHistogram(std::size_t bins)
      : pairs(bins, 0), normal(bins, 0.0), tangential(bins, 0.0) {}
};

/// Points sorted into a regular grid of cells no narrower than half the cut-off.
struct CellGrid {
  std::array<int, 3> n{1, 1, 1};
  std::array<double, 3> lo{}, size{};
  std::array<bool, 3> periodic{};
  std::vector<std::size_t> start;  ///< cell c holds sorted points [start[c], start[c+1])
  std::vector<double> x, y, z, fn, ft;

  int cellCount() const { return n[0] * n[1] * n[2]; }
  int axisIndex(int axis, double v) const {
    int k = static_cast<int>(std::floor((v - lo[axis]) / size[axis]));
    if (periodic[axis]) {
      k %= n[axis];
      if (k < 0) k += n[axis];
    } else {
      k = std::clamp(k, 0, n[axis] - 1);
    }
    return k;
  }
  int linear(int ix, int iy, int iz) const { return (iz * n[1] + iy) * n[0] + ix; }
};

/// Cells are at least cutoff / kCellsPerCutoff wide, so a pair within the cut-off lies at most
/// kCellsPerCutoff cells apart on each axis (half-width cells: 1.7x fewer candidate pairs than
/// cut-off-wide cells).
constexpr int kCellsPerCutoff = 2;

CellGrid buildGrid(const ContactPoints& p, const BulkRegion& region, double cutoff) {
  const double cellWidth = cutoff / kCellsPerCutoff;
  CellGrid grid;
  const std::size_t m = p.x.size();
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  const std::vector<double>* coords[3] = {&p.x, &p.y, &p.z};
  for (int a = 0; a < 3; ++a) {
    if (m > 0) {
      const auto [mn, mx] = std::minmax_element(coords[a]->begin(), coords[a]->end());
      lo[a] = *mn;
      hi[a] = *mx;
    }
  }
  if (region.periodic()) {
    grid.periodic = {true, true, false};
    lo[0] = region.x0;
    hi[0] = region.x0 + region.lx;
    lo[1] = region.y0;
    hi[1] = region.y0 + region.ly;
  }
  for (int a = 0; a < 3; ++a) {
    const double extent = std::max(hi[a] - lo[a], 1e-12);
    grid.n[a] = std::max(1, static_cast<int>(std::floor(extent / cellWidth)));
    grid.lo[a] = lo[a];
    grid.size[a] = grid.periodic[a] ? extent / grid.n[a] : std::max(extent / grid.n[a], cellWidth);
  }
  // counting sort of the points by cell
  std::vector<int> cellOf(m);
  grid.start.assign(static_cast<std::size_t>(grid.cellCount()) + 1, 0);
  for (std::size_t i = 0; i < m; ++i) {
    cellOf[i] = grid.linear(grid.axisIndex(0, p.x[i]), grid.axisIndex(1, p.y[i]),
                            grid.axisIndex(2, p.z[i]));
    ++grid.start[static_cast<std::size_t>(cellOf[i]) + 1];
  }
  for (std::size_t c = 1; c < grid.start.size(); ++c) grid.start[c] += grid.start[c - 1];
  std::vector<std::size_t> fill(grid.start.begin(), grid.start.end() - 1);
  grid.x.resize(m);
  grid.y.resize(m);
  grid.z.resize(m);
  grid.fn.resize(m);
  grid.ft.resize(m);
  // periodic coordinates are stored wrapped into the cell, so that |dx| < L for every pair
  auto wrap = [&](int axis, double v) {
    if (!grid.periodic[axis]) return v;
    const double length = grid.size[axis] * grid.n[axis];
    v -= length * std::floor((v - grid.lo[axis]) / length);
    return v >= grid.lo[axis] + length ? v - length : v;
  };
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t slot = fill[static_cast<std::size_t>(cellOf[i])]++;
    grid.x[slot] = wrap(0, p.x[i]);
    grid.y[slot] = wrap(1, p.y[i]);
    grid.z[slot] = p.z[i];
    grid.fn[slot] = p.fn[i];
    grid.ft[slot] = p.ft[i];
  }
  return grid;
}

/// Distinct cells within kCellsPerCutoff of c on each axis (wrapped or clipped), index >= c.
std::vector<int> upperNeighbours(const CellGrid& g, int c) {
  const int ix = c % g.n[0];
  const int iy = (c / g.n[0]) % g.n[1];
  const int iz = c / (g.n[0] * g.n[1]);
  std::vector<int> out;
  constexpr int kReach = kCellsPerCutoff;
  for (int dz = -kReach; dz <= kReach; ++dz) {
    for (int dy = -kReach; dy <= kReach; ++dy) {
      for (int dx = -kReach; dx <= kReach; ++dx) {
        int k[3] = {ix + dx, iy + dy, iz + dz};
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          if (g.periodic[a]) {
            k[a] = (k[a] % g.n[a] + g.n[a]) % g.n[a];
          } else if (k[a] < 0 || k[a] >= g.n[a]) {
            inside = false;
          }
        }
        if (!inside) continue;
        const int nb = g.linear(k[0], k[1], k[2]);
        if (nb >= c) out.push_back(nb);
      }
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

template <bool kPeriodic>
void countPairs(const CellGrid& g, const BulkRegion& region, double rMax, double dr,
                std::vector<PairHistogram>& perThread) {
  const double rMax2 = rMax * rMax;
  const double invDr = 1.0 / dr;
  const double lx = region.lx, ly = region.ly;
  const double halfLx = 0.5 * lx, halfLy = 0.5 * ly;
  const int cells = g.cellCount();
  const std::size_t bins = perThread.front().pairs.size();
#pragma omp parallel for schedule(static, 1)
  for (int c = 0; c < cells; ++c) {
#ifdef _OPENMP
    PairHistogram& h = perThread[static_cast<std::size_t>(omp_get_thread_num())];
#else
    PairHistogram& h = perThread.front();
#endif
    const std::size_t aBegin = g.start[static_cast<std::size_t>(c)];
    const std::size_t aEnd = g.start[static_cast<std::size_t>(c) + 1];
    if (aBegin == aEnd) continue;
    for (int nb : upperNeighbours(g, c)) {
      const std::size_t bBegin = g.start[static_cast<std::size_t>(nb)];
      const std::size_t bEnd = g.start[static_cast<std::size_t>(nb) + 1];
      for (std::size_t i = aBegin; i < aEnd; ++i) {
        const double xi = g.x[i], yi = g.y[i], zi = g.z[i];
        const double fni = g.fn[i], fti = g.ft[i];
        for (std::size_t j = (nb == c ? i + 1 : bBegin); j < bEnd; ++j) {
          double dx = xi - g.x[j];
          double dy = yi - g.y[j];
          const double dz = zi - g.z[j];
          if constexpr (kPeriodic) {
            // minimum image; branch-free, coordinates are wrapped so |dx| < lx
            dx -= lx * static_cast<double>(dx > halfLx) - lx * static_cast<double>(dx < -halfLx);
            dy -= ly * static_cast<double>(dy > halfLy) - ly * static_cast<double>(dy < -halfLy);
          }
          const double r2 = dx * dx + dy * dy + dz * dz;
          if (r2 >= rMax2) continue;
          const auto k = std::min(bins - 1, static_cast<std::size_t>(std::sqrt(r2) * invDr));
          ++h.pairs[k];
          h.normal[k] += fni * g.fn[j];
          h.tangential[k] += fti * g.ft[j];
        }
      }
    }
  }
}

/// 4-point Gauss–Legendre nodes and weights on [-1, 1].
constexpr std::array<double, 4> kGaussNodes = {-0.8611363115940526, -0.3399810435848563,
                                               0.3399810435848563, 0.8611363115940526};
constexpr std::array<double, 4> kGaussWeights = {0.3478548451374538, 0.6521451548625461,
                                                 0.6521451548625461, 0.3478548451374538};

/// Area of the part of a sphere of radius r about height z inside the slab [zMin, zMax]:
/// a spherical zone has area 2 pi r h, h its height (Archimedes).
double slabShellArea(double z, double r, double zMin, double zMax) {
  const double h = std::min(z + r, zMax) - std::max(z - r, zMin);
  return h > 0.0 ? 2.0 * M_PI * r * h : 0.0;
}

/// Fraction of a horizontal circle of radius s, centred at distance rho0 from the axis, that
/// lies inside the cylinder of radius big.
double circleInsideFraction(double rho0, double s, double big) {
  if (s <= 0.0) return rho0 <= big ? 1.0 : 0.0;
  if (rho0 + s <= big) return 1.0;
  if (s >= rho0 + big || rho0 >= big + s) return 0.0;
  const double c = (rho0 * rho0 + s * s - big * big) / (2.0 * rho0 * s);
  return std::acos(std::clamp(c, -1.0, 1.0)) / M_PI;
}

/// Area of the part of a sphere of radius r about (rho0, z) inside the cylindrical bulk:
/// 2 pi r^2 times the integral over u = cos(polar angle) in the slab of the inside fraction of
/// the circle of latitude u (midpoint rule, 24 nodes).
double cylinderShellArea(double rho0, double z, double r, const BulkRegion& region) {
  const double ua = std::max(-1.0, (region.zMin - z) / r);
  const double ub = std::min(1.0, (region.zMax - z) / r);
  if (ub <= ua) return 0.0;
  constexpr int kNodes = 24;
  const double du = (ub - ua) / kNodes;
  double sum = 0.0;
  for (int q = 0; q < kNodes; ++q) {
    const double u = ua + (q + 0.5) * du;
    sum += circleInsideFraction(rho0, r * std::sqrt(std::max(0.0, 1.0 - u * u)), region.radius);
  }
  return 2.0 * M_PI * r * r * sum * du;
}

/// sum_i V_k(i): the part of shell k of every point inside the region.
std::vector<double> shellVolumes(const ContactPoints& p, const BulkRegion& region, std::size_t bins,
                                 double dr) {
  std::vector<double> volume(bins, 0.0);
  if (p.x.empty()) return volume;
  const double h = std::max(region.zMax - region.zMin, 1e-12);
  const double dzCell = region.periodic() ? std::min(dr, 0.02) : 0.25;
  const auto nz = static_cast<std::size_t>(std::ceil(h / dzCell));
  auto zCell = [&](double z) {
    const auto k = static_cast<long>(std::floor((z - region.zMin) / dzCell));
    return static_cast<std::size_t>(std::clamp<long>(k, 0, static_cast<long>(nz) - 1));
  };
  // integrate the shell area over each bin with Gauss–Legendre, per group of points
  auto addBins = [&](double weight, auto&& area) {
    for (std::size_t k = 0; k < bins; ++k) {
      const double mid = (k + 0.5) * dr;
      double v = 0.0;
      for (std::size_t q = 0; q < kGaussNodes.size(); ++q)
        v += kGaussWeights[q] * area(mid + 0.5 * dr * kGaussNodes[q]);
      volume[k] += weight * 0.5 * dr * v;
    }
  };
  if (region.periodic()) {
    std::vector<double> counts(nz, 0.0);
    for (double z : p.z) counts[zCell(z)] += 1.0;
    for (std::size_t c = 0; c < nz; ++c) {
      if (counts[c] == 0.0) continue;
      const double zc = region.zMin + (c + 0.5) * dzCell;
      addBins(counts[c], [&](double r) { return slabShellArea(zc, r, region.zMin, region.zMax); });
    }
  } else {
    const double dRho = 0.25;
    const auto nRho = static_cast<std::size_t>(std::ceil(region.radius / dRho)) + 1;
    std::vector<double> counts(nz * nRho, 0.0);
    for (std::size_t i = 0; i < p.x.size(); ++i) {
      const double rho = std::hypot(p.x[i], p.y[i]);
      const auto kr = std::min(nRho - 1, static_cast<std::size_t>(rho / dRho));
      counts[zCell(p.z[i]) * nRho + kr] += 1.0;
    }
    for (std::size_t c = 0; c < counts.size(); ++c) {
      if (counts[c] == 0.0) continue;
      const double zc = region.zMin + (c / nRho + 0.5) * dzCell;
      const double rhoc = (c % nRho + 0.5) * dRho;
      addBins(counts[c], [&](double r) { return cylinderShellArea(rhoc, zc, r, region); });
    }
  }
  return volume;
}

}  // namespace

PairStatistics pairStatistics(const ContactPoints& points, const BulkRegion& region, double rMax,
                              double dr, bool wantCorrelation, bool wantRdf) {
  PairStatistics out;
  if (!wantCorrelation && !wantRdf) return out;
  if (!(rMax > 0.0) || !(dr > 0.0))
    throw std::invalid_argument("pairStatistics: rMax and dr must be > 0");
  const auto bins = static_cast<std::size_t>(std::ceil(rMax / dr - 1e-9));
  const double cutoff = bins * dr;
  if (region.periodic() && (2.0 * cutoff > region.lx || 2.0 * cutoff > region.ly))
    throw std::invalid_argument("AnalysisConfig: rMax = " + std::to_string(rMax) +
                                " must be <= half the periodic box (" +
                                std::to_string(std::min(region.lx, region.ly)) + ")");

  const CellGrid grid = buildGrid(points, region, cutoff);
#ifdef _OPENMP
  const auto threads = static_cast<std::size_t>(omp_get_max_threads());
#else
  const std::size_t threads = 1;
#endif
  std::vector<PairHistogram> perThread(threads, PairHistogram(bins));
  if (region.periodic()) {
    countPairs<true>(grid, region, cutoff, dr, perThread);
  } else {
    countPairs<false>(grid, region, cutoff, dr, perThread);
  }
  PairHistogram total(bins);
  for (const PairHistogram& h : perThread) {
    for (std::size_t k = 0; k < bins; ++k) {
      total.pairs[k] += h.pairs[k];
      total.normal[k] += h.normal[k];
      total.tangential[k] += h.tangential[k];
    }
  }

  std::vector<double> r(bins);
  for (std::size_t k = 0; k < bins; ++k) r[k] = (k + 0.5) * dr;
  if (wantCorrelation) {
    schema::ForceCorrelation fc;
    fc.r = r;
    fc.binWidth = dr;
    for (std::size_t k = 0; k < bins; ++k) {
      const double n = static_cast<double>(total.pairs[k]);
      fc.pairs.push_back(total.pairs[k]);
      fc.normal.push_back(n > 0 ? total.normal[k] / n : schema::kNotANumber);
      fc.tangential.push_back(n > 0 ? total.tangential[k] / n : schema::kNotANumber);
    }
    out.forceCorrelation = std::move(fc);
  }
  if (wantRdf) {
    schema::ContactRdf rdf;
    rdf.r = r;
    rdf.binWidth = dr;
    rdf.points = points.x.size();
    rdf.method = "edge-corrected";
    const double volume = region.volume();
    rdf.density = volume > 0.0 ? points.x.size() / volume : schema::kNotANumber;
    const std::vector<double> shells = shellVolumes(points, region, bins, dr);
    for (std::size_t k = 0; k < bins; ++k) {
      const double expected = rdf.density * shells[k];
      rdf.g.push_back(expected > 0.0 ? 2.0 * total.pairs[k] / expected : schema::kNotANumber);
    }
    out.contactRdf = std::move(rdf);
  }
  return out;
}

}  // namespace granular::analysis
