#include "granular/engine/LammpsIO.hpp"

#include <algorithm>
#include <charconv>
#include <istream>
#include <map>
#include <numbers>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace granular::engine {
namespace {

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// The horizontal box of a packing's cell.
void horizontalBox(const schema::Packing& p, double& xlo, double& xhi, double& ylo, double& yhi) {
  if (p.cell.scene == schema::SceneKind::Cylinder) {
    const double r = 0.5 * p.cell.cylinderDiameter;
    xlo = ylo = -r;
    xhi = yhi = r;
  } else {
    xlo = ylo = 0.0;
    xhi = p.cell.lx;
    yhi = p.cell.ly;
  }
}

}  // namespace

void writeLammpsData(const schema::Packing& packing, std::ostream& out, double zlo, double zhi) {
  double xlo, xhi, ylo, yhi;
  horizontalBox(packing, xlo, xhi, ylo, yhi);
  const bool hasFrozen = std::any_of(packing.particles.begin(), packing.particles.end(),
                                     [](const schema::Particle& q) { return q.frozen; });
  out << "granular packing (atom_style sphere; type 1 mobile, type 2 frozen)\n\n"
      << packing.particles.size() << " atoms\n" << (hasFrozen ? 2 : 1) << " atom types\n\n"
      << num(xlo) << ' ' << num(xhi) << " xlo xhi\n"
      << num(ylo) << ' ' << num(yhi) << " ylo yhi\n"
      << num(zlo) << ' ' << num(zhi) << " zlo zhi\n\nAtoms # sphere\n\n";
  for (const schema::Particle& q : packing.particles) {
    const double diameter = 2.0 * q.radius;
    const double density = q.mass / (std::numbers::pi / 6.0 * diameter * diameter * diameter);
    out << q.id + 1 << ' ' << (q.frozen ? 2 : 1) << ' ' << num(diameter) << ' ' << num(density)
        << ' ' << num(q.position[0]) << ' ' << num(q.position[1]) << ' ' << num(q.position[2]) << '\n';
  }
  out << "\nVelocities\n\n";
  for (const schema::Particle& q : packing.particles) {
    out << q.id + 1;
    for (double v : q.velocity) out << ' ' << num(v);
    for (double w : q.spin) out << ' ' << num(w);
    out << '\n';
  }
}

LammpsState readLammpsData(std::istream& in) {
  LammpsState state;
  std::string line;
  long lineNo = 0;
  long atoms = -1;
  struct Atom {
    int type = 1;
    ParticleState p;
  };
  std::map<long, Atom> byId;
  enum class Section { Header, Atoms, Velocities, Other } section = Section::Header;
  auto fail = [&](const std::string& why) {
    throw std::runtime_error("LAMMPS data line " + std::to_string(lineNo) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++lineNo;
    if (lineNo == 1) continue;  // the title line
    const std::string content = line.substr(0, line.find('#'));
    std::istringstream s(content);
    std::string first;
    if (!(s >> first)) continue;
    if (first == "Atoms") {
      section = Section::Atoms;
      continue;
    }
    if (first == "Velocities") {
      section = Section::Velocities;
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(first[0]))) {
      section = Section::Other;  // Masses, Pair Coeffs, ...: not needed for spheres
      continue;
    }
    if (section == Section::Header) {
      std::istringstream h(content);
      double a = 0, b = 0;
      std::string k1, k2;
      h >> a;
      if (content.find("atoms") != std::string::npos && content.find("types") == std::string::npos) {
        atoms = static_cast<long>(a);
      } else if (content.find("xlo") != std::string::npos) {
        h >> b;
        state.xlo = a;
        state.xhi = b;
      } else if (content.find("ylo") != std::string::npos) {
        h >> b;
        state.ylo = a;
        state.yhi = b;
      } else if (content.find("zlo") != std::string::npos) {
        h >> b;
        state.zlo = a;
        state.zhi = b;
      }
      continue;
    }
    std::istringstream r(content);
    long id = 0;
    if (!(r >> id)) fail("expected an atom id");
    if (section == Section::Atoms) {
      Atom a;
      double diameter = 0, density = 0;
      if (!(r >> a.type >> diameter >> density >> a.p.position.x >> a.p.position.y >> a.p.position.z)) {
        fail("expected: id type diameter density x y z");
      }
      if (diameter <= 0 || density <= 0) fail("diameter and density must be > 0");
      a.p.radius = 0.5 * diameter;
      a.p.mass = density * std::numbers::pi / 6.0 * diameter * diameter * diameter;
      byId[id] = a;
    } else if (section == Section::Velocities) {
      const auto it = byId.find(id);
      if (it == byId.end()) fail("velocity of an unknown atom " + std::to_string(id));
      ParticleState& p = it->second.p;
      if (!(r >> p.velocity.x >> p.velocity.y >> p.velocity.z >> p.spin.x >> p.spin.y >> p.spin.z)) {
        fail("expected: id vx vy vz wx wy wz");
      }
    }
  }
  if (atoms >= 0 && static_cast<long>(byId.size()) != atoms) {
    throw std::runtime_error("LAMMPS data: header says " + std::to_string(atoms) + " atoms, found " +
                             std::to_string(byId.size()));
  }
  for (const auto& [id, a] : byId) (a.type == 2 ? state.frozen : state.mobile).push_back(a.p);
  return state;
}

namespace {

/// The lines every dump frame starts with: timestep, count, box bounds.
void writeDumpHeader(const schema::Packing& packing, std::int64_t step, const char* countItem,
                     std::size_t count, std::ostream& out) {
  double xlo, xhi, ylo, yhi, zhi = 0.0;
  horizontalBox(packing, xlo, xhi, ylo, yhi);
  for (const auto& q : packing.particles) zhi = std::max(zhi, q.position[2] + q.radius);
  const bool periodic = packing.cell.scene != schema::SceneKind::Cylinder;
  out << "ITEM: TIMESTEP\n" << step << "\nITEM: " << countItem << '\n' << count
      << "\nITEM: BOX BOUNDS " << (periodic ? "pp pp fm" : "fm fm fm") << '\n'
      << num(xlo) << ' ' << num(xhi) << '\n' << num(ylo) << ' ' << num(yhi) << '\n'
      << num(packing.cell.baseZ) << ' ' << num(zhi) << '\n';
}

}  // namespace

void writeLammpsAtomsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out) {
  writeDumpHeader(packing, step, "NUMBER OF ATOMS", packing.particles.size(), out);
  out << "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius\n";
  for (const auto& q : packing.particles) {
    out << q.id + 1 << ' ' << (q.frozen ? 2 : 1);
    for (const auto* v : {&q.position, &q.velocity, &q.spin}) {
      for (double c : *v) out << ' ' << num(c);
    }
    out << ' ' << num(q.radius) << '\n';
  }
}

void writeLammpsContactsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out) {
  writeDumpHeader(packing, step, "NUMBER OF ENTRIES", packing.contacts.size(), out);
  out << "ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy cz overlap\n";
  for (const auto& c : packing.contacts) {
    out << c.i + 1 << ' ' << (c.j >= 0 ? c.j + 1 : 0) << ' ' << schema::contactKindName(c.kind);
    for (const auto* v : {&c.normalForce, &c.tangentialForce, &c.point}) {
      for (double x : *v) out << ' ' << num(x);
    }
    out << ' ' << num(c.overlap) << '\n';
  }
}

}  // namespace granular::engine
