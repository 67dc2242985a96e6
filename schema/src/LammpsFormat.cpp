#include "granular/schema/LammpsFormat.hpp"

#include <algorithm>
#include <numbers>

#include "granular/schema/NumberText.hpp"

namespace granular::schema {
namespace {

void appendValues(std::string& out, const Vec3& v) {
  for (double c : v) {
    out += ' ';
    appendShortest(out, c);
  }
}

/// "lo hi" of axis k (and the data file's "xlo xhi" names after them).
void appendBounds(std::string& out, const LammpsBox& box, int k) {
  appendShortest(out, box.lo[k]);
  out += ' ';
  appendShortest(out, box.hi[k]);
}

}  // namespace

double lammpsTop(const Packing& packing) {
  double top = packing.cell.baseZ;
  for (const Particle& q : packing.particles) top = std::max(top, q.position[2] + q.radius);
  return top;
}

LammpsBox lammpsBox(const Cell& cell, double zlo, double zhi) {
  LammpsBox box;
  box.periodic = cell.scene != SceneKind::Cylinder;
  if (box.periodic) {
    box.lo = {0.0, 0.0, zlo};
    box.hi = {cell.lx, cell.ly, zhi};
  } else {
    const double r = 0.5 * cell.cylinderDiameter;
    box.lo = {-r, -r, zlo};
    box.hi = {r, r, zhi};
  }
  return box;
}

int lammpsContactKind(const Contact& contact) {
  switch (contact.kind) {
    case ContactKind::ParticleParticle:
      return 1;
    case ContactKind::ParticleFrozen:
      return 2;
    case ContactKind::ParticleWall:
      return contact.wall == WallKind::Cylinder ? 4 : 3;
  }
  return 0;
}

void appendLammpsDataHeader(std::string& out, const LammpsBox& box, std::size_t atoms,
                            bool frozenType) {
  static const char* const kAxes[] = {"x", "y", "z"};
  out += "granular packing (atom_style sphere; type 1 mobile, type 2 frozen)\n\n";
  appendInteger(out, static_cast<std::int64_t>(atoms));
  out += " atoms\n";
  out += frozenType ? "2 atom types\n\n" : "1 atom types\n\n";
  for (int k = 0; k < 3; ++k) {
    appendBounds(out, box, k);
    out += std::string(" ") + kAxes[k] + "lo " + kAxes[k] + "hi\n";
  }
  out += "\nAtoms # sphere\n\n";
}

void appendLammpsDataAtom(std::string& out, const Particle& p) {
  const double diameter = 2.0 * p.radius;
  const double density = p.mass / (std::numbers::pi / 6.0 * diameter * diameter * diameter);
  appendInteger(out, p.id + 1);
  out += p.frozen ? " 2 " : " 1 ";
  appendShortest(out, diameter);
  out += ' ';
  appendShortest(out, density);
  appendValues(out, p.position);
  out += '\n';
}

void appendLammpsDataVelocitiesHeader(std::string& out) { out += "\nVelocities\n\n"; }

void appendLammpsDataVelocity(std::string& out, const Particle& p) {
  appendInteger(out, p.id + 1);
  appendValues(out, p.velocity);
  appendValues(out, p.spin);
  out += '\n';
}

void appendLammpsDumpHeader(std::string& out, const LammpsBox& box, std::int64_t step,
                            bool contacts, std::size_t count) {
  out += "ITEM: TIMESTEP\n";
  appendInteger(out, step);
  out += contacts ? "\nITEM: NUMBER OF ENTRIES\n" : "\nITEM: NUMBER OF ATOMS\n";
  appendInteger(out, static_cast<std::int64_t>(count));
  out += box.periodic ? "\nITEM: BOX BOUNDS pp pp fm\n" : "\nITEM: BOX BOUNDS fm fm fm\n";
  for (int k = 0; k < 3; ++k) {
    appendBounds(out, box, k);
    out += '\n';
  }
  out += contacts ? "ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy cz overlap\n"
                  : "ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius\n";
}

void appendLammpsDumpAtom(std::string& out, const Particle& p) {
  appendInteger(out, p.id + 1);
  out += p.frozen ? " 2" : " 1";
  appendValues(out, p.position);
  appendValues(out, p.velocity);
  appendValues(out, p.spin);
  out += ' ';
  appendShortest(out, p.radius);
  out += '\n';
}

void appendLammpsDumpContact(std::string& out, const Contact& c) {
  appendInteger(out, c.i + 1);
  out += ' ';
  appendInteger(out, c.j >= 0 ? c.j + 1 : 0);
  out += ' ';
  appendInteger(out, lammpsContactKind(c));
  appendValues(out, c.normalForce);
  appendValues(out, c.tangentialForce);
  appendValues(out, c.point);
  out += ' ';
  appendShortest(out, c.overlap);
  out += '\n';
}

}  // namespace granular::schema
