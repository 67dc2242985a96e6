#pragma once
/// The aggregate of a speed-accuracy study, from stored data only: per run its cost (wall time,
/// particle-steps/s), its values and their errors against the reference job, the Pareto front
/// of (wall time, error) per quantity; the restitution of each setting and the stability map of
/// its contact model come from the study's probe job (`granular-worker probe`).

#include <boost/json/value.hpp>
#include <optional>
#include <string>
#include <vector>

#include "granular/schema/SpeedAccuracy.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// Relative speed of the binary collisions whose restitution each run reports [d/tau].
inline constexpr double kRestitutionProbeSpeed = 1.0;

/// The runs of a speed-accuracy study, read from the store: reference first, then the dt series
/// (coarse to fine), then the kn series (the probe job is not a run). Runs without a result
/// (queued, running, refused by the engine, stopped by a guard) carry their state and diagnostic
/// and no values; the restitution is NaN until the probe job has succeeded.
std::vector<schema::SpeedAccuracyRun> speedAccuracyRuns(schema::Store& store,
                                                        const std::string& studyId);

/// {"quantities", "reference", "noise_floor" (the seed run's errors), "runs": [...]} (errors:
/// relative for phi_bulk, z_mean, beta and mean_overlap, the KS distance of P(f_n) for pfn_ks,
/// and for restitution the mean over 8 contact phases of |e / e_reference - 1|, e_reference the
/// reference run's mean). The probe job measures the restitution of every setting the engine
/// accepts, also where the pour itself was stopped by a runtime guard; a refused setting has
/// none.
boost::json::value speedAccuracyJson(const std::vector<schema::SpeedAccuracyRun>& runs);

/// The job id of a speed-accuracy study's probe job (its member of series "probe"), if any.
std::optional<std::string> probeJobOf(schema::Store& store, const std::string& studyId);

/// The stability map the study's probe job stored; nullopt until the probe has succeeded.
/// Throws std::invalid_argument when the stored map is malformed.
std::optional<schema::StabilityMap> storedStabilityMap(schema::Store& store,
                                                       const std::string& studyId);

/// Kolmogorov-Smirnov distance of two densities on the same bins (f: bin centres).
double ksDistance(const std::vector<double>& fa, const std::vector<double>& pa,
                  const std::vector<double>& fb, const std::vector<double>& pb);

/// Marks run.pareto[q] for every quantity: no other run (reference excluded) is at least as
/// fast and as accurate, and better in one (the reference and the seed run are not candidates).
void markParetoFront(std::vector<schema::SpeedAccuracyRun>& runs);

}  // namespace granular::server
