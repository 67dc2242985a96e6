#pragma once
/// Reading a finished LAMMPS pour back into a schema::Packing: the final state (write_data),
/// the pair contacts (dump local of pair/local and property/local) and the wall contacts
/// (the per-atom arrays of the fix wall/gran `contacts` keyword), with the same conventions
/// as Simulation::packing(): forces on i, i the mobile particle of a pf contact and the
/// smaller id of a pp contact, contact point in the middle of the overlap (on the wall
/// surface for a wall), normal from j (or the wall) towards i, ids = LAMMPS atom id - 1.

#include <string>

#include "granular/engine/SceneSpec.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::lammps {

/// Reads DeckFiles::kFinal, kPairs and kWalls of `directory`. Throws std::runtime_error naming
/// the file and line on missing or malformed output.
schema::Packing readLammpsPacking(const engine::SceneSpec& spec, const std::string& directory);

}  // namespace granular::lammps
