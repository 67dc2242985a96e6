// The pour protocol: a rough base of frozen particles made from the seed, then N
// particles placed at random without overlap in a dilute column above the base, at rest.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <unordered_map>

#include "State.hpp"
#include "granular/schema/ConfigError.hpp"

namespace granular::engine {
namespace {

/// A uniform grid of unit cells that answers "does a sphere of diameter 1 here overlap any
/// placed one?" in O(1); periodic in x and y when the scene is.
class PlacementGrid {
 public:
  PlacementGrid(bool periodic, double lx, double ly) : m_periodic(periodic), m_lx(lx), m_ly(ly) {
    if (periodic) {
      m_nx = std::max(1, static_cast<int>(std::floor(lx)));
      m_ny = std::max(1, static_cast<int>(std::floor(ly)));
    }
  }

  bool overlaps(const V3& p, double minDistance) const {
    const long cx = cellX(p.x), cy = cellY(p.y), cz = static_cast<long>(std::floor(p.z));
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          const auto it = m_cells.find(key(wrapX(cx + dx), wrapY(cy + dy), cz + dz));
          if (it == m_cells.end()) continue;
          for (const V3& q : it->second) {
            V3 d = p - q;
            if (m_periodic) {
              d.x -= m_lx * std::round(d.x / m_lx);
              d.y -= m_ly * std::round(d.y / m_ly);
            }
            if (dot(d, d) < minDistance * minDistance) return true;
          }
        }
    return false;
  }

  void insert(const V3& p) {
    m_cells[key(cellX(p.x), cellY(p.y), static_cast<long>(std::floor(p.z)))].push_back(p);
  }

 private:
  long cellX(double x) const {
    if (!m_periodic) return static_cast<long>(std::floor(x));
    return std::clamp(static_cast<long>(std::floor(x / m_lx * m_nx)), 0L,
                      static_cast<long>(m_nx - 1));
  }
  long cellY(double y) const {
    if (!m_periodic) return static_cast<long>(std::floor(y));
    return std::clamp(static_cast<long>(std::floor(y / m_ly * m_ny)), 0L,
                      static_cast<long>(m_ny - 1));
  }
  long wrapX(long c) const { return m_periodic ? (c % m_nx + m_nx) % m_nx : c; }
  long wrapY(long c) const { return m_periodic ? (c % m_ny + m_ny) % m_ny : c; }
  static std::uint64_t key(long x, long y, long z) {
    return (static_cast<std::uint64_t>(x + (1L << 20)) << 42) ^
           (static_cast<std::uint64_t>(y + (1L << 20)) << 21) ^
           static_cast<std::uint64_t>(z + (1L << 20));
  }
  bool m_periodic;
  double m_lx, m_ly;
  int m_nx = 1, m_ny = 1;
  std::unordered_map<std::uint64_t, std::vector<V3>> m_cells;
};

/// A random horizontal position inside the scene's cross-section, at least `margin` from a wall.
V3 randomColumnPoint(const SceneSpec& spec, Random& rng, double margin, double z) {
  if (spec.scene == SceneKind::Cylinder) {
    const double r = 0.5 * spec.cylinderDiameter - margin;
    for (;;) {
      const double x = rng.uniform(-r, r), y = rng.uniform(-r, r);
      if (x * x + y * y <= r * r) return {x, y, z};
    }
  }
  return {rng.uniform(0.0, spec.lx), rng.uniform(0.0, spec.ly), z};
}

}  // namespace

Simulation Simulation::pour(const SceneSpec& spec) {
  validateScene(spec);
  const bool periodic = spec.scene != SceneKind::Cylinder;
  const double radius = 0.5, diameter = 1.0;

  // rough base: random sequential addition of frozen spheres with centres in a slab of
  // height diameter/2 above the plane, until `attempts` tries in a row fail (jammed layer)
  std::vector<ParticleState> frozen;
  PlacementGrid baseGrid(periodic, spec.lx, spec.ly);
  if (spec.scene == SceneKind::PeriodicRough) {
    Random baseRng(spec.seed ^ 0x6261736562617365ULL);  // an independent stream for the base
    const double area = spec.lx * spec.ly;
    const long failuresToStop = static_cast<long>(200.0 * area) + 1000;
    long failures = 0;
    while (failures < failuresToStop) {
      const V3 p =
          randomColumnPoint(spec, baseRng, 0.0, radius + baseRng.uniform(0.0, 0.5 * diameter));
      if (baseGrid.overlaps(p, diameter)) {
        ++failures;
        continue;
      }
      failures = 0;
      baseGrid.insert(p);
      ParticleState f;
      f.position = p;
      frozen.push_back(f);
    }
  }
  double floorZ = 0.0;
  for (const ParticleState& f : frozen) floorZ = std::max(floorZ, f.position.z + radius);

  // the dilute column: volume fraction `fill` over the base area
  const double area = periodic
                          ? spec.lx * spec.ly
                          : std::numbers::pi * std::pow(0.5 * spec.cylinderDiameter - radius, 2);
  double height = static_cast<double>(spec.n) * std::numbers::pi / 6.0 / (spec.fill * area);
  height = std::max(height, diameter);
  Random rng(spec.seed);
  PlacementGrid grid(periodic, spec.lx, spec.ly);
  for (const ParticleState& f : frozen) grid.insert(f.position);
  std::vector<ParticleState> mobile;
  mobile.reserve(static_cast<std::size_t>(spec.n));
  const double zLow = floorZ + radius + 0.05;
  const int attemptsPerParticle = 2000;
  for (std::int64_t k = 0; k < spec.n; ++k) {
    bool placed = false;
    while (!placed) {
      for (int a = 0; a < attemptsPerParticle; ++a) {
        const V3 p = randomColumnPoint(spec, rng, radius + 1e-3, zLow + rng.uniform(0.0, height));
        if (grid.overlaps(p, diameter * (1.0 + 1e-6))) continue;
        grid.insert(p);
        ParticleState s;
        s.position = p;
        mobile.push_back(s);
        placed = true;
        break;
      }
      if (!placed) height *= 1.05;  // the column is nearly jammed: let it grow a little
    }
  }
  Simulation sim(spec, mobile, frozen);
  sim.m_state->rng = rng;
  return sim;
}

}  // namespace granular::engine
