#include "granular/lammps/LammpsResult.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "granular/engine/LammpsIO.hpp"
#include "granular/lammps/LammpsDeck.hpp"

namespace granular::lammps {
namespace {

namespace fs = std::filesystem;
using schema::Vec3;

/// The rows of the last frame of a LAMMPS dump (after its ITEM: ATOMS / ENTRIES line).
std::vector<std::vector<double>> lastFrame(const fs::path& path, std::size_t columns) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("LAMMPS wrote no " + path.filename().string());
  std::vector<std::vector<double>> rows;
  std::string line;
  long lineNo = 0;
  bool body = false;
  while (std::getline(in, line)) {
    ++lineNo;
    if (line.rfind("ITEM: TIMESTEP", 0) == 0) {
      rows.clear();
      body = false;
    } else if (line.rfind("ITEM: ATOMS", 0) == 0 || line.rfind("ITEM: ENTRIES", 0) == 0) {
      body = true;
    } else if (line.rfind("ITEM:", 0) == 0) {
      body = false;
    } else if (body) {
      std::istringstream s(line);
      std::vector<double> row;
      for (double v; s >> v;) row.push_back(v);
      if (row.size() != columns) {
        throw std::runtime_error(path.filename().string() + " line " + std::to_string(lineNo) +
                                 ": expected " + std::to_string(columns) + " numbers");
      }
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

Vec3 scaled(double a, const Vec3& v) { return {a * v[0], a * v[1], a * v[2]}; }
Vec3 minus(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dotProduct(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

schema::Packing readLammpsPacking(const engine::SceneSpec& spec, const std::string& directory) {
  const fs::path dir(directory);
  const bool cylinder = spec.scene == schema::SceneKind::Cylinder;
  schema::Packing p;
  p.cell.scene = spec.scene;
  p.cell.lx = cylinder ? 0.0 : spec.lx;
  p.cell.ly = cylinder ? 0.0 : spec.ly;
  p.cell.cylinderDiameter = cylinder ? spec.cylinderDiameter : 0.0;
  p.cell.baseZ = 0.0;
  p.gravity = spec.gravity;
  p.friction = spec.mu;

  // particles: mobile first (LAMMPS ids 1..N), then frozen, positions wrapped into the cell
  std::ifstream data(dir / DeckFiles::kFinal);
  if (!data) throw std::runtime_error("LAMMPS wrote no " + std::string(DeckFiles::kFinal));
  const engine::LammpsState state = engine::readLammpsData(data);
  const std::size_t nMobile = state.mobile.size();
  auto wrap = [&](Vec3 x) {
    if (!cylinder) {
      x[0] -= spec.lx * std::floor(x[0] / spec.lx);
      x[1] -= spec.ly * std::floor(x[1] / spec.ly);
    }
    return x;
  };
  for (std::size_t k = 0; k < nMobile + state.frozen.size(); ++k) {
    const bool frozen = k >= nMobile;
    const engine::ParticleState& s = frozen ? state.frozen[k - nMobile] : state.mobile[k];
    schema::Particle q;
    q.id = static_cast<std::int64_t>(k);
    q.position = wrap({s.position.x, s.position.y, s.position.z});
    if (!frozen) {
      q.velocity = {s.velocity.x, s.velocity.y, s.velocity.z};
      q.spin = {s.spin.x, s.spin.y, s.spin.z};
    }
    q.radius = s.radius;
    q.mass = s.mass;
    q.frozen = frozen;
    if (frozen) p.cell.roughBaseTop = std::max(p.cell.roughBaseTop, q.position[2] + q.radius);
    p.particles.push_back(q);
  }
  p.particleMass = nMobile > 0 ? p.particles[0].mass : 1.0;
  const auto count = static_cast<std::int64_t>(p.particles.size());

  // pair contacts: id1 id2 dist force ft_x ft_y ft_z (ft on id1); a pair may appear twice
  // across processor boundaries
  std::set<std::pair<std::int64_t, std::int64_t>> seen;
  for (const auto& row : lastFrame(dir / DeckFiles::kPairs, 7)) {
    std::int64_t a = static_cast<std::int64_t>(row[0]) - 1,
                 b = static_cast<std::int64_t>(row[1]) - 1;
    if (a < 0 || b < 0 || a >= count || b >= count || a == b) {
      throw std::runtime_error("pairs.dump: atom id out of range");
    }
    const schema::Particle& pa = p.particles[static_cast<std::size_t>(a)];
    const schema::Particle& pb = p.particles[static_cast<std::size_t>(b)];
    const double radsum = pa.radius + pb.radius;
    if (!(row[2] < radsum) || (pa.frozen && pb.frozen)) continue;  // a neighbour, not a contact
    if (!seen.insert({std::min(a, b), std::max(a, b)}).second) continue;
    // geometry from the final positions, minimum image in the periodic directions
    Vec3 d = minus(pa.position, pb.position);
    if (!cylinder) {
      d[0] -= spec.lx * std::round(d[0] / spec.lx);
      d[1] -= spec.ly * std::round(d[1] / spec.ly);
    }
    const double r = std::sqrt(dotProduct(d, d));
    Vec3 n = scaled(1.0 / r, d);
    Vec3 fn = scaled(row[3], n);  // LAMMPS `force`: the normal force, positive when repulsive
    Vec3 ft{row[4], row[5], row[6]};
    // i is the mobile particle of a pf contact, the smaller id of a pp contact
    if (pa.frozen || (!pb.frozen && a > b)) {
      std::swap(a, b);
      fn = scaled(-1.0, fn);
      ft = scaled(-1.0, ft);
      n = scaled(-1.0, n);
    }
    const schema::Particle& pi = p.particles[static_cast<std::size_t>(a)];
    schema::Contact c;
    c.i = a;
    c.j = b;
    c.kind = (pa.frozen || pb.frozen) ? schema::ContactKind::ParticleFrozen
                                      : schema::ContactKind::ParticleParticle;
    c.overlap = radsum - r;
    c.normal = n;
    c.normalForce = fn;
    c.tangentialForce = ft;
    c.point = wrap(minus(pi.position, scaled(pi.radius - 0.5 * c.overlap, n)));
    p.contacts.push_back(c);
  }

  // wall contacts: id, then per wall fix (floor, side): flag, force by the wall
  const std::size_t walls = cylinder ? 2 : 1;
  const double wallRadius = 0.5 * spec.cylinderDiameter;
  for (const auto& row : lastFrame(dir / DeckFiles::kWalls, 1 + 4 * walls)) {
    const std::int64_t id = static_cast<std::int64_t>(row[0]) - 1;
    if (id < 0 || id >= static_cast<std::int64_t>(nMobile)) {
      throw std::runtime_error("walls.dump: atom id out of range");
    }
    const schema::Particle& q = p.particles[static_cast<std::size_t>(id)];
    const Vec3& x = q.position;
    for (std::size_t w = 0; w < walls; ++w) {
      Vec3 n{0.0, 0.0, 1.0}, point{x[0], x[1], 0.0};
      double overlap = q.radius - x[2];
      if (w == 1) {
        const double rho = std::hypot(x[0], x[1]);
        if (rho <= 0.0) continue;
        n = {-x[0] / rho, -x[1] / rho, 0.0};
        point = {x[0] / rho * wallRadius, x[1] / rho * wallRadius, x[2]};
        overlap = rho + q.radius - wallRadius;
      }
      if (!(overlap > 0.0)) continue;
      const Vec3 force{row[2 + 4 * w], row[3 + 4 * w], row[4 + 4 * w]};
      schema::Contact c;
      c.i = id;
      c.j = -1;
      c.kind = schema::ContactKind::ParticleWall;
      c.wall = w == 0 ? schema::WallKind::Base : schema::WallKind::Cylinder;
      c.overlap = overlap;
      c.normal = n;
      c.normalForce = scaled(dotProduct(force, n), n);
      c.tangentialForce = minus(force, c.normalForce);
      c.point = point;
      p.contacts.push_back(c);
    }
  }
  schema::sortContacts(p.contacts);
  return p;
}

}  // namespace granular::lammps
