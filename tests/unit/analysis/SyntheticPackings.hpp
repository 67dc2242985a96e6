#pragma once
// Synthetic packings with known answers for the analysis tests and the benchmark.

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "granular/schema/Packing.hpp"

namespace granular::analysis::testing {

/// Simple cubic lattice, spacing 1, spheres of radius 0.5 touching: nx x ny columns of
/// `layers` particles, centres at (i + 0.5, j + 0.5, k + 0.5) on a flat base at z = 0.
/// A periodic-flat cell of nx x ny, or (cylinder) the columns inside diameter D centred on 0.
inline schema::Packing cubicLattice(int nx, int ny, int layers, bool cylinder = false,
                                    double diameter = 0.0) {
  schema::Packing p;
  p.cell.scene = cylinder ? schema::SceneKind::Cylinder : schema::SceneKind::PeriodicFlat;
  p.cell.lx = cylinder ? 0.0 : nx;
  p.cell.ly = cylinder ? 0.0 : ny;
  p.cell.cylinderDiameter = cylinder ? diameter : 0.0;
  p.friction = 0.5;
  std::int64_t id = 0;
  for (int k = 0; k < layers; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        schema::Particle q;
        q.position = {i + 0.5, j + 0.5, k + 0.5};
        if (cylinder) {
          q.position[0] -= 0.5 * nx;
          q.position[1] -= 0.5 * ny;
          if (std::hypot(q.position[0], q.position[1]) > 0.5 * diameter - 0.5) continue;
        }
        q.id = id++;
        p.particles.push_back(q);
      }
    }
  }
  return p;
}

/// Adds a particle-particle contact between particles a and b (indices = ids), contact point
/// midway (minimum image in a periodic cell), normal from b to a, with force magnitudes fn, ft.
inline void addPairContact(schema::Packing& p, std::size_t a, std::size_t b, double fn, double ft) {
  const schema::Vec3& ra = p.particles[a].position;
  const schema::Vec3& rb = p.particles[b].position;
  schema::Vec3 d{ra[0] - rb[0], ra[1] - rb[1], ra[2] - rb[2]};
  if (p.cell.scene != schema::SceneKind::Cylinder) {
    d[0] -= p.cell.lx * std::nearbyint(d[0] / p.cell.lx);
    d[1] -= p.cell.ly * std::nearbyint(d[1] / p.cell.ly);
  }
  const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  schema::Contact c;
  c.i = p.particles[a].id;
  c.j = p.particles[b].id;
  c.kind = schema::ContactKind::ParticleParticle;
  c.normal = {d[0] / r, d[1] / r, d[2] / r};
  c.normalForce = {fn * c.normal[0], fn * c.normal[1], fn * c.normal[2]};
  // any direction perpendicular to the normal
  schema::Vec3 t{-c.normal[1], c.normal[0], 0.0};
  double tn = std::hypot(t[0], t[1]);
  if (tn < 1e-9) {
    t = {1.0, 0.0, 0.0};
    tn = 1.0;
  }
  c.tangentialForce = {ft * t[0] / tn, ft * t[1] / tn, ft * t[2] / tn};
  c.point = {rb[0] + 0.5 * d[0], rb[1] + 0.5 * d[1], rb[2] + 0.5 * d[2]};
  c.overlap = 1.0 - r;
  p.contacts.push_back(c);
}

/// Adds a contact with the flat base under particle a.
inline void addBaseContact(schema::Packing& p, std::size_t a, double fn) {
  schema::Contact c;
  c.i = p.particles[a].id;
  c.j = -1;
  c.kind = schema::ContactKind::ParticleWall;
  c.wall = schema::WallKind::Base;
  c.normal = {0.0, 0.0, 1.0};
  c.normalForce = {0.0, 0.0, fn};
  c.point = {p.particles[a].position[0], p.particles[a].position[1], 0.0};
  p.contacts.push_back(c);
}

/// A contact whose geometry is synthetic: point and normal given, forces given; i, j are any
/// two existing particles (only the point, the normal and the forces matter to the statistic).
inline void addSyntheticContact(schema::Packing& p, const schema::Vec3& point,
                                const schema::Vec3& normal, double fn, double ft,
                                std::int64_t i = 0, std::int64_t j = 1) {
  schema::Contact c;
  c.i = i;
  c.j = j;
  c.kind = schema::ContactKind::ParticleParticle;
  c.point = point;
  c.normal = normal;
  c.normalForce = {fn * normal[0], fn * normal[1], fn * normal[2]};
  c.tangentialForce = {ft, 0.0, 0.0};
  p.contacts.push_back(c);
}

/// Samples seed Eq. 1, P(f) ∝ (1 - b e^{-f^2}) e^{-beta f}, exactly: an Exp(beta) proposal
/// accepted with probability 1 - b e^{-f^2} (0 <= b <= 1).
class ForceLawSampler {
 public:
  ForceLawSampler(double b, double beta) : m_b(b), m_proposal(beta) {}
  template <typename Rng>
  double operator()(Rng& rng) {
    for (;;) {
      const double f = m_proposal(rng);
      if (m_uniform(rng) < 1.0 - m_b * std::exp(-f * f)) return f;
    }
  }

 private:
  double m_b;
  std::exponential_distribution<double> m_proposal;
  std::uniform_real_distribution<double> m_uniform{0.0, 1.0};
};

/// Normalisation and mean of seed Eq. 1 with a = 1: Z = 1/beta - b I0, M = 1/beta^2 - b I1,
/// I0 = int_0^inf e^{-f^2 - beta f} df = (sqrt(pi)/2) e^{beta^2/4} erfc(beta/2),
/// I1 = int_0^inf f e^{-f^2 - beta f} df = 1/2 - (beta/2) I0.
inline void forceLawMoments(double b, double beta, double& z, double& mean) {
  const double i0 = 0.5 * std::sqrt(M_PI) * std::exp(0.25 * beta * beta) * std::erfc(0.5 * beta);
  const double i1 = 0.5 - 0.5 * beta * i0;
  z = 1.0 / beta - b * i0;
  mean = (1.0 / (beta * beta) - b * i1) / z;
}

/// The beta for which seed Eq. 1 with this b has mean 1 (bisection: the mean falls with beta).
inline double betaForUnitMean(double b) {
  double lo = 0.5, hi = 3.0;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    double z = 0.0, mean = 0.0;
    forceLawMoments(b, mid, z, mean);
    (mean > 1.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace granular::analysis::testing
