#pragma once
/// The LAMMPS backend of a job (`"engine": "lammps"`): the same pour as granular's
/// (Simulation::pour from the seed: rough base and dilute column), written as a LAMMPS data
/// file; a deck with the same physics, settle criteria and guards (LammpsDeck); LAMMPS run on
/// K MPI ranks as a child process in the job directory; its final state and contact forces read
/// back into the same schema::Packing (LammpsResult).

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "granular/engine/Simulation.hpp"
#include "granular/lammps/LammpsProcess.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/Packing.hpp"

namespace granular::lammps {

/// A LAMMPS run that could not give a packing: the program is missing, LAMMPS stopped with an
/// error or died, or its output is unreadable. `code()` is "lammps_missing", "lammps_error" or
/// "lammps_output". (A guard that fires inside LAMMPS is an engine::SimulationError.)
class LammpsError : public schema::LabelledError<std::runtime_error> {
 public:
  using LabelledError::LabelledError;
  /// "lammps_missing", "lammps_error" or "lammps_output".
  const std::string& code() const noexcept { return label(); }
};

/// Callbacks of a LAMMPS run; each may be empty. `progress` gets one report per progress line
/// of the deck (every `progressEvery` steps); `cancelled` is polled every ~100 ms and stops
/// LAMMPS (RunEnd::Cancelled; there is no checkpoint: a new run starts afresh).
struct LammpsCallbacks {
  std::function<void(const engine::Progress&)> progress;
  std::function<bool()> cancelled;
  std::int64_t progressEvery = 10000;
};

/// A finished LAMMPS pour.
struct LammpsRun {
  schema::Packing packing;  ///< empty when cancelled
  engine::RunEnd end = engine::RunEnd::Running;
  std::int64_t steps = 0;
  double time = 0.0;         ///< [tau]
  double wallSeconds = 0.0;  ///< of the LAMMPS process, start-up included
  int ranks = 1;
  std::size_t frozen = 0;
  std::string lammpsVersion;  ///< e.g. "29 Sep 2021 - Update 2"
  std::string command;        ///< the command line that ran it
};

/// Pours `spec` with LAMMPS on `spec.threads` MPI ranks in `directory` (created if needed).
/// On success the data and dump files are removed (the deck and log.lammps stay) unless the
/// environment has GRANULAR_LAMMPS_KEEP=1.
/// Throws schema::ConfigError for a scene LAMMPS cannot model (checkLammpsCanModel) or a bad
/// spec, engine::SimulationError when a guard fires (energy blow-up or NaN, overlap beyond the
/// bound), LammpsError for everything else that goes wrong.
LammpsRun runLammpsPour(const engine::SceneSpec& spec, const std::string& directory,
                        const LammpsCallbacks& callbacks = {},
                        const LaunchConfig& launch = LaunchConfig::fromEnvironment());

}  // namespace granular::lammps
