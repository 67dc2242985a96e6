#pragma once
/// The engine's checks at a study's submission, asked of `granular-worker check` (a child
/// process: granulard does not link the engine): whether the engine accepts each job spec
/// (dt below the critical time step, a scene LAMMPS can model) and the binary collision times
/// that put a speed-accuracy study's dt in steps per collision.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpec.hpp"

namespace granular::server {

/// How long one check may take before the submission fails [s].
inline constexpr double kEngineCheckTimeoutSeconds = 60.0;

/// One job spec to check.
struct EngineJobCheck {
  std::string params;            ///< the job spec as JSON text
  bool allowUnstableDt = false;  ///< accept dt at or above the critical time step
  bool lammps = false;           ///< also refuse a LAMMPS job whose scene LAMMPS cannot model
};

/// The contact model whose collision times are wanted (exact values are passed on).
struct CollisionTimeRequest {
  schema::ContactLaw law = schema::ContactLaw::Hooke;
  double kn = 0.0, kt = 0.0, gammaN = 0.0;
  std::vector<double> knFactors;  ///< softened copies: kn * f, gamma_n * sqrt(f)
};

/// The engine's answers. `collisionTimes` is empty when a job was refused.
struct EngineCheckAnswer {
  std::vector<std::optional<schema::ConfigError>> refusals;  ///< one per job, in order
  std::optional<double> collisionTime;                       ///< of the request's model [tau]
  std::vector<double> softenedCollisionTimes;                ///< one per kn factor [tau]
};

/// Runs `worker check` on the jobs (and the collision times, when asked and no job is refused).
/// Throws std::runtime_error when the worker cannot answer (not found, crashed, timed out).
EngineCheckAnswer askEngine(const std::filesystem::path& worker,
                            const std::vector<EngineJobCheck>& jobs,
                            const std::optional<CollisionTimeRequest>& collisionTimes);

}  // namespace granular::server
