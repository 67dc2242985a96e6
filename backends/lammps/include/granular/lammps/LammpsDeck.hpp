#pragma once
/// The LAMMPS input deck of a pour: the same scene, physics, settle criteria and guards as
/// granular's Simulation::run (settle criteria and runtime guards), written as a loop of short
/// `run`s with the checks between them (LAMMPS `if`/`jump`), then the final state and contact
/// forces.
///
/// Files in the run directory: reads `initial.data`; writes `log.lammps` (with the lines
/// `GRANULAR_PROGRESS step=S ke=K`, `GRANULAR_FAIL code=C step=S ...` and
/// `GRANULAR_END criterion=C step=S`), and on success `final.data` (write_data), `pairs.dump`
/// (dump local: atom ids, distance, normal force, tangential force on the first atom) and
/// `walls.dump` (per mobile atom: the wall fixes' contact flag and force by the wall).

#include <cstdint>
#include <string>

#include "granular/engine/SceneSpec.hpp"

namespace granular::lammps {

/// What the deck needs beyond the scene.
struct DeckOptions {
  std::size_t mobileCount = 0;
  bool hasFrozen = false;
  /// Kinetic-energy bound [m g d]: a larger total kinetic energy is a blow-up (the engine's
  /// bound: twice the initial total energy).
  double energyBound = 0.0;
  /// Steps between progress lines (rounded up to a multiple of the check interval).
  std::int64_t progressEvery = 10000;
};

/// The deck text and the schedule it follows.
struct Deck {
  std::string text;
  std::int64_t checkEvery = 0;  ///< steps of one `run` between checks
  std::int64_t stepsMax = 0;    ///< the time limit in steps
};

/// Names of the files of a run directory.
struct DeckFiles {
  static constexpr const char* kDeck = "in.granular";
  static constexpr const char* kInitial = "initial.data";
  static constexpr const char* kLog = "log.lammps";
  static constexpr const char* kFinal = "final.data";
  static constexpr const char* kPairs = "pairs.dump";
  static constexpr const char* kWalls = "walls.dump";
};

/// Writes the deck of a pour of `spec` (call checkLammpsCanModel first). The settle rules are
/// the engine's: the mean kinetic energy per particle is sampled every clamp(hold_steps/10, 1,
/// 100) steps, and the kinetic criterion holds when it stayed below ke_ratio for hold_steps;
/// every window_steps the structural one compares the window with the previous: largest
/// displacement below max_displacement, the same contacts (count and id-weighted count of
/// every particle's contacts, walls included), the window's largest sampled mean kinetic
/// energy below structural_ke_ratio. The guards (kinetic energy above the bound or NaN,
/// overlap above spec.overlapBound) are checked at the end of every run of checkEvery steps.
Deck settleDeck(const engine::SceneSpec& spec, const DeckOptions& options);

}  // namespace granular::lammps
