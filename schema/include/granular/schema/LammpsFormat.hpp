#pragma once
/// LAMMPS text formats of a packing, piece by piece so that a writer can stream them (the HTTP
/// API serves them row by row from the store; engine/LammpsIO writes whole packings):
/// - data files of atom_style sphere (`Atoms # sphere`: id type diameter density x y z;
///   `Velocities`: id vx vy vz wx wy wz), type 1 = mobile, type 2 = frozen;
/// - `dump custom` frames of the particles (`ITEM: ATOMS id type x y z vx vy vz omegax omegay
///   omegaz radius`), which LAMMPS read_dump and OVITO read;
/// - `dump local` frames of the contacts (`ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy
///   cz overlap`; numbers only, as OVITO's dump local reader expects: see lammpsContactKind).
/// Atom ids are particle ids + 1 (LAMMPS ids start at 1); numbers are written shortest
/// round-trip, so a value read back is the stored double.
/// Facts from the LAMMPS manual (read_data, dump, dump local); no LAMMPS code.

#include <cstddef>
#include <cstdint>
#include <string>

#include "granular/schema/Packing.hpp"

namespace granular::schema {

/// The box the files declare: the cell horizontally (periodic scenes [0, Lx] x [0, Ly], the
/// cylinder its square [-D/2, D/2]^2), [zlo, zhi] vertically.
struct LammpsBox {
  Vec3 lo{};
  Vec3 hi{};
  bool periodic = true;  ///< x and y periodic ("pp pp fm"); false: the cylinder ("fm fm fm")
};

LammpsBox lammpsBox(const Cell& cell, double zlo, double zhi);

/// The files' zhi: the top of the highest particle (at least the cell's base plane).
double lammpsTop(const Packing& packing);

/// The dump local `kind` column: 1 two mobile particles (pp), 2 with a frozen base particle
/// (pf), 3 with the flat base plane, 4 with the cylinder wall (3 and 4: CSV kind pw, j = 0).
int lammpsContactKind(const Contact& contact);

/// The data file up to the first atom line.
void appendLammpsDataHeader(std::string& out, const LammpsBox& box, std::size_t atoms,
                            bool frozenType);
/// One line of `Atoms # sphere` (density from the particle's mass and diameter).
void appendLammpsDataAtom(std::string& out, const Particle& p);
/// The lines between the last atom and the first velocity.
void appendLammpsDataVelocitiesHeader(std::string& out);
void appendLammpsDataVelocity(std::string& out, const Particle& p);

/// The lines a dump frame starts with, through its ITEM: ATOMS (contacts false) or
/// ITEM: ENTRIES (contacts true) line.
void appendLammpsDumpHeader(std::string& out, const LammpsBox& box, std::int64_t step,
                            bool contacts, std::size_t count);
void appendLammpsDumpAtom(std::string& out, const Particle& p);
void appendLammpsDumpContact(std::string& out, const Contact& c);

}  // namespace granular::schema
