#include "granular/engine/LammpsIO.hpp"

#include "granular/schema/LammpsFormat.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <istream>
#include <map>
#include <numbers>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace granular::engine {
void writeLammpsData(const schema::Packing& packing, std::ostream& out, double zlo, double zhi) {
  const bool hasFrozen = std::any_of(packing.particles.begin(), packing.particles.end(),
                                     [](const schema::Particle& q) { return q.frozen; });
  std::string text;
  schema::appendLammpsDataHeader(text, schema::lammpsBox(packing.cell, zlo, zhi),
                                 packing.particles.size(), hasFrozen);
  for (const schema::Particle& q : packing.particles) schema::appendLammpsDataAtom(text, q);
  schema::appendLammpsDataVelocitiesHeader(text);
  for (const schema::Particle& q : packing.particles) schema::appendLammpsDataVelocity(text, q);
  out << text;
}

namespace {

/// An atom of a data file: its type (2: frozen) and state.
struct DataAtom {
  int type = 1;
  ParticleState p;
};

/// Reads one header line ("N atoms", "xlo xhi", ...) into the atom count or the box.
void readDataHeaderLine(const std::string& content, LammpsState& state, long& atoms) {
  std::istringstream h(content);
  double a = 0, b = 0;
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
}

/// Reads an `Atoms` (atom_style sphere) line; returns an empty string or what is wrong.
std::string readDataAtomLine(std::istringstream& r, long id, std::map<long, DataAtom>& byId) {
  DataAtom a;
  double diameter = 0, density = 0;
  if (!(r >> a.type >> diameter >> density >> a.p.position.x >> a.p.position.y >> a.p.position.z)) {
    return "expected: id type diameter density x y z";
  }
  if (diameter <= 0 || density <= 0) return "diameter and density must be > 0";
  a.p.radius = 0.5 * diameter;
  a.p.mass = density * std::numbers::pi / 6.0 * diameter * diameter * diameter;
  byId[id] = a;
  return {};
}

/// Reads a `Velocities` line of a known atom; returns an empty string or what is wrong.
std::string readDataVelocityLine(std::istringstream& r, long id, std::map<long, DataAtom>& byId) {
  const auto it = byId.find(id);
  if (it == byId.end()) return "velocity of an unknown atom " + std::to_string(id);
  ParticleState& p = it->second.p;
  if (!(r >> p.velocity.x >> p.velocity.y >> p.velocity.z >> p.spin.x >> p.spin.y >> p.spin.z)) {
    return "expected: id vx vy vz wx wy wz";
  }
  return {};
}

}  // namespace

LammpsState readLammpsData(std::istream& in) {
  LammpsState state;
  std::string line;
  long lineNo = 0;
  long atoms = -1;
  std::map<long, DataAtom> byId;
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
    if (std::isalpha(static_cast<unsigned char>(first[0]))) {
      // Masses, Pair Coeffs, ...: not needed for spheres
      section = first == "Atoms"        ? Section::Atoms
                : first == "Velocities" ? Section::Velocities
                                        : Section::Other;
      continue;
    }
    if (section == Section::Header) {
      readDataHeaderLine(content, state, atoms);
      continue;
    }
    std::istringstream r(content);
    long id = 0;
    if (!(r >> id)) fail("expected an atom id");
    std::string wrong;
    if (section == Section::Atoms) wrong = readDataAtomLine(r, id, byId);
    if (section == Section::Velocities) wrong = readDataVelocityLine(r, id, byId);
    if (!wrong.empty()) fail(wrong);
  }
  if (atoms >= 0 && static_cast<long>(byId.size()) != atoms) {
    throw std::runtime_error("LAMMPS data: header says " + std::to_string(atoms) +
                             " atoms, found " + std::to_string(byId.size()));
  }
  for (const auto& [id, a] : byId) (a.type == 2 ? state.frozen : state.mobile).push_back(a.p);
  return state;
}

namespace {

/// Both dumps' box: the cell, from the base plane to the highest particle top.
schema::LammpsBox dumpBox(const schema::Packing& packing) {
  return schema::lammpsBox(packing.cell, packing.cell.baseZ, schema::lammpsTop(packing));
}

}  // namespace

void writeLammpsAtomsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out) {
  std::string text;
  schema::appendLammpsDumpHeader(text, dumpBox(packing), step, false, packing.particles.size());
  for (const auto& q : packing.particles) schema::appendLammpsDumpAtom(text, q);
  out << text;
}

void writeLammpsContactsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out) {
  std::string text;
  schema::appendLammpsDumpHeader(text, dumpBox(packing), step, true, packing.contacts.size());
  for (const auto& c : packing.contacts) schema::appendLammpsDumpContact(text, c);
  out << text;
}

}  // namespace granular::engine
