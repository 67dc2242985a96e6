#pragma once
/// LAMMPS interchange, so that granular and LAMMPS can start from the identical state and be
/// compared, and LAMMPS/OVITO users can read our packings:
/// - data files of atom_style sphere (Atoms: id type diameter density x y z; Velocities:
///   id vx vy vz wx wy wz), type 1 = mobile, type 2 = frozen;
/// - dump files: atoms (`ITEM: ATOMS id type x y z vx vy vz omegax omegay omegaz radius`) and
///   contacts as `dump local` (`ITEM: ENTRIES i j kind fnx fny fnz ftx fty ftz cx cy cz overlap`,
///   kind as schema::lammpsContactKind numbers it).
/// The text of each is schema/LammpsFormat's (the HTTP API streams the same lines).
/// Facts from the LAMMPS manual (read_data, dump, dump local formats); no LAMMPS code.

#include <iosfwd>
#include <string>
#include <vector>

#include "granular/engine/Simulation.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::engine {

/// The particles of a data file, split by type (1 mobile, 2 frozen), ordered by atom id.
struct LammpsState {
  std::vector<ParticleState> mobile;
  std::vector<ParticleState> frozen;
  double xlo = 0, xhi = 0, ylo = 0, yhi = 0, zlo = 0, zhi = 0;
};

/// Writes a LAMMPS data file (atom_style sphere) of the packing; atom id = particle id + 1.
/// The box spans the periodic cell in x, y (or the cylinder) and [zlo, zhi] in z.
void writeLammpsData(const schema::Packing& packing, std::ostream& out, double zlo, double zhi);

/// Reads a data file written by writeLammpsData (or by LAMMPS write_data with atom_style
/// sphere). Throws std::runtime_error naming the line on malformed input.
LammpsState readLammpsData(std::istream& in);

/// Writes one `ITEM: TIMESTEP` frame of the particles (dump custom style).
void writeLammpsAtomsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out);

/// Writes one frame of the contacts (dump local style); wall contacts have j = 0. The box of
/// both dumps spans [cell.baseZ, the highest particle top] in z.
void writeLammpsContactsDump(const schema::Packing& packing, std::int64_t step, std::ostream& out);

}  // namespace granular::engine
