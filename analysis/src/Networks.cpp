#include "granular/analysis/Networks.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace granular::analysis {

double verticalAngleDeg(const schema::Vec3& n) {
  const double norm = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(norm > 0.0)) return schema::kNotANumber;
  const double c = std::min(1.0, std::abs(n[2]) / norm);
  return std::acos(c) * 180.0 / M_PI;
}

schema::ContactAngles contactAngles(const std::vector<schema::Vec3>& directions,
                                    const std::vector<double>& fn, double fcut,
                                    double binWidthDeg) {
  if (directions.size() != fn.size())
    throw std::invalid_argument("contactAngles: directions and fn differ in length");
  const auto bins = static_cast<std::size_t>(std::lround(90.0 / binWidthDeg));
  if (bins == 0 || std::abs(bins * binWidthDeg - 90.0) > 1e-9)
    throw std::invalid_argument("contactAngles: binWidthDeg must divide 90");
  std::vector<std::size_t> all(bins, 0);
  std::vector<std::size_t> strong(bins, 0);
  schema::ContactAngles out;
  out.fcut = fcut;
  out.binWidthDeg = binWidthDeg;
  for (std::size_t c = 0; c < directions.size(); ++c) {
    const double theta = verticalAngleDeg(directions[c]);
    if (!std::isfinite(theta)) continue;
    const auto k = std::min(bins - 1, static_cast<std::size_t>(theta / binWidthDeg));
    ++all[k];
    ++out.allCount;
    if (fn[c] > fcut) {
      ++strong[k];
      ++out.strongCount;
    }
  }
  for (std::size_t k = 0; k < bins; ++k) {
    out.thetaDeg.push_back((k + 0.5) * binWidthDeg);
    out.all.push_back(out.allCount ? all[k] / (out.allCount * binWidthDeg) : 0.0);
    out.strong.push_back(out.strongCount ? strong[k] / (out.strongCount * binWidthDeg) : 0.0);
  }
  return out;
}

namespace {

/// Disjoint sets with union by size and path halving.
class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : m_parent(n), m_size(n, 1) {
    std::iota(m_parent.begin(), m_parent.end(), std::size_t{0});
  }
  std::size_t find(std::size_t x) {
    while (m_parent[x] != x) {
      m_parent[x] = m_parent[m_parent[x]];
      x = m_parent[x];
    }
    return x;
  }
  /// Merges the sets of a and b; returns the size of the merged set, 0 if already one set.
  std::size_t unite(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return 0;
    if (m_size[a] < m_size[b]) std::swap(a, b);
    m_parent[b] = a;
    m_size[a] += m_size[b];
    return m_size[a];
  }

 private:
  std::vector<std::size_t> m_parent;
  std::vector<std::size_t> m_size;
};

}  // namespace

schema::ForceNetworks forceNetworks(const std::vector<Bond>& bonds, std::size_t particleCount,
                                    const std::vector<double>& fcutGrid) {
  for (const Bond& b : bonds) {
    if (b.i >= particleCount || b.j >= particleCount)
      throw std::invalid_argument("forceNetworks: bond names a particle beyond particleCount");
  }
  // bonds by decreasing f_n; thresholds by decreasing value, so bonds only ever get added
  std::vector<std::size_t> order(bonds.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return bonds[a].fn > bonds[b].fn; });
  std::vector<std::size_t> thresholds(fcutGrid.size());
  std::iota(thresholds.begin(), thresholds.end(), std::size_t{0});
  std::stable_sort(thresholds.begin(), thresholds.end(),
                   [&](std::size_t a, std::size_t b) { return fcutGrid[a] > fcutGrid[b]; });

  double totalForce = 0.0;
  for (const Bond& b : bonds) totalForce += b.fn;
  const std::size_t g = fcutGrid.size();
  schema::ForceNetworks out;
  out.fcut = fcutGrid;
  out.contactsAbove.assign(g, 0.0);
  out.contactsBelow.assign(g, 0.0);
  out.forceAbove.assign(g, 0.0);
  out.forceBelow.assign(g, 0.0);
  out.coordination.assign(g, schema::kNotANumber);
  out.meanClusterSize.assign(g, schema::kNotANumber);
  out.largestCluster.assign(g, 0);
  out.clusters.assign(g, 0);
  out.particles.assign(g, 0);

  UnionFind sets(particleCount);
  std::vector<std::size_t> degree(particleCount, 0);
  std::size_t added = 0;
  std::size_t nodes = 0;
  std::size_t components = 0;
  std::size_t largest = 0;
  double forceAdded = 0.0;
  for (std::size_t t : thresholds) {
    const double cut = fcutGrid[t];
    // add every bond with f_n > cut
    while (added < order.size() && bonds[order[added]].fn > cut) {
      const Bond& b = bonds[order[added]];
      for (std::size_t end : {b.i, b.j}) {
        if (degree[end]++ == 0) {
          ++nodes;
          ++components;
          largest = std::max<std::size_t>(largest, 1);
        }
      }
      if (const std::size_t merged = sets.unite(b.i, b.j); merged > 0) {
        --components;
        largest = std::max(largest, merged);
      }
      forceAdded += b.fn;
      ++added;
    }
    const double contacts = bonds.empty() ? 0.0 : double(added) / double(bonds.size());
    const double force = totalForce > 0.0 ? forceAdded / totalForce : 0.0;
    out.contactsAbove[t] = contacts;
    out.contactsBelow[t] = 1.0 - contacts;
    out.forceAbove[t] = force;
    out.forceBelow[t] = 1.0 - force;
    out.particles[t] = nodes;
    out.clusters[t] = components;
    out.largestCluster[t] = largest;
    if (nodes > 0) {
      out.coordination[t] = 2.0 * double(added) / double(nodes);
      out.meanClusterSize[t] = double(nodes) / double(components);
    }
  }
  return out;
}

}  // namespace granular::analysis
