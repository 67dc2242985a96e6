#pragma once
/// JobResult: what a finished job reports, as the worker writes it to `result.json` (the last
/// file of a job directory: its presence means the directory is complete) and the daemon reads
/// it back. Its one JSON mapping is in JobResultJson.hpp.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "granular/schema/JobSpec.hpp"
#include "granular/schema/Statistics.hpp"

namespace granular::schema {

/// How the pour ended, next to the analysis' packing scalars in the "packing" block.
struct SettleOutcome {
  bool settled = false;     ///< a settle criterion held before the time limit
  std::string criterion;    ///< "kinetic" | "structural" | "time_limit" (engine::runEndName)
  double time = 0.0;        ///< simulated time at the end [tau]
  std::int64_t frozen = 0;  ///< frozen (rough-base) particles
};

/// The "packing" block: the analysis' scalars (the mean and largest overlap of the
/// particle-particle contacts among them) and the settle outcome.
struct PackingOutcome {
  PackingScalars scalars;
  SettleOutcome settle;
};

/// run.model: the model the engine integrated (asked of the simulation, not of the spec) and
/// the statistics that were computed.
struct RunModel {
  ContactLaw law = ContactLaw::Hooke;
  bool friction = false;           ///< tangential springs and torques
  bool tangentialDamping = false;  ///< the gamma_t term
  bool rotation = false;           ///< spins integrated
  /// "periodic_x", "periodic_y", "periodic_z", "flat_base" | "flat_base_backstop",
  /// "rough_base", "cylinder_wall".
  std::vector<std::string> boundaries;
  std::int64_t mobile = 0;
  std::int64_t frozen = 0;
  double dt = 0.0;                      ///< [tau]
  double criticalTimeStep = 0.0;        ///< [tau]
  std::vector<std::string> statistics;  ///< the statistics blocks present in the result

  /// "hooke/frictionless", "hertz/friction", "hooke/friction/tangential-damping", ...
  std::string kernel() const {
    return std::string(contactLawName(law)) +
           (friction ? (tangentialDamping ? "/friction/tangential-damping" : "/friction")
                     : "/frictionless");
  }
};

/// The LAMMPS run of a job with "engine": "lammps".
struct LammpsRunInfo {
  int mpiRanks = 1;
  std::string lammpsVersion;
  std::string command;  ///< the command line that ran it
};

/// The "run" block: how long and how fast, on which engine, with which model.
struct RunRecord {
  std::int64_t steps = 0;
  double wallSeconds = 0.0;
  double particleStepsPerSecond = 0.0;
  int threads = 1;
  std::string engineVersion;
  EngineKind engine = EngineKind::Granular;
  std::int64_t neighbourBuilds = 0;  ///< engine "granular" only
  std::int64_t fusedSteps = 0;       ///< engine "granular" only
  LammpsRunInfo lammps;              ///< engine "lammps" only
  RunModel model;
  /// Peak resident memory of the process that held the particles (the worker; LAMMPS' largest
  /// rank for engine "lammps") when the run ended [bytes]; empty when unknown (JSON null).
  std::optional<std::int64_t> peakMemoryBytes;
  /// peakMemoryBytes over the particles, mobile and frozen [bytes]; NaN when unknown.
  double bytesPerParticle = kNotANumber;
};

/// Why a run failed: a code ("simulation_error", "internal_error", a LAMMPS code), a
/// sentence, and where it is known the step and the particle.
struct JobError {
  std::string code;
  std::string message;
  std::optional<std::int64_t> step;
  std::optional<std::int64_t> particle;
};

/// The outcome of one job. A succeeded job has warnings, packing, run and statistics; a failed
/// one has error. params is the resolved spec the job ran.
struct JobResult {
  bool succeeded = false;
  JobSpec params;
  /// What to read the results with care for, in words: the run did not settle, the bulk is
  /// small, a fit was skipped (analysis::statisticsWarnings). Empty: nothing to say.
  std::vector<std::string> warnings;
  PackingOutcome packing;
  RunRecord run;
  Statistics statistics;
  JobError error;
};

}  // namespace granular::schema
