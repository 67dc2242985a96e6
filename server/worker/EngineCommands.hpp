#pragma once
/// The worker's commands besides `run`: the engine's answers that the daemon, which does not
/// link the engine, needs.
///
///   granular-worker check REQUEST.json
///     validates job specs as the engine would run them and measures binary collision times
///     (a study's submission); prints one JSON object on stdout.
///   granular-worker probe SPEC.json --out DIR
///     a probe job: the restitution of every setting of a speed-accuracy study and the
///     stability map of its k_n; writes DIR/result.json and DIR/plots/stability.svg.

#include <string>

namespace granular::server {

/// Exit codes shared with `run`: 0 done, 1 failed (diagnostic in result.json), 2 bad input.
inline constexpr int kWorkerExitFailed = 1;
inline constexpr int kWorkerExitBadSpec = 2;

/// `check`: REQUEST is {"jobs": [{"params": "<job spec JSON text>", "allow_unstable_dt": bool,
/// "lammps": bool}], "collision_times": {"law", "kn", "kt", "gamma_n", "kn_factors": [...]}}
/// (both optional; numbers in the exact spelling of schema::exactNumber). Prints {"jobs": [null
/// | {"field", "message"}], "collision_times": {"base": t, "kn": [t...]}}: per job the engine's
/// refusal (null: accepted; "lammps": also whether LAMMPS can model it), and the contact time of
/// a head-on collision at 1 d/tau for the model and for each softened k_n (gamma_n scaled by
/// the square root of the factor) [tau], exact, measured only when every job was accepted.
/// Returns the exit code.
int runCheckCommand(const std::string& requestPath);

/// `probe`: SPEC is a probe job's params, {"probe": "speed-accuracy", "restitution_speed",
/// "stability_kn" (optional: the default k_n), "jobs": [{"id", "params": "<job spec text>"}]}.
/// Writes result.json with statistics "restitution" ({"speed", "jobs": {id: {"restitution",
/// "phases": [...]}}}: the mean over 8 contact phases and each phase, NaN where the engine
/// refuses the setting or the particles do not separate) and "stability_map"
/// (schema::stabilityMapToJson, exact spelling), and the map's picture. Returns the exit code.
int runProbeCommand(const std::string& specPath, const std::string& outDir);

}  // namespace granular::server
