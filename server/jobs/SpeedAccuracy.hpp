#pragma once
/// The aggregate of a speed-accuracy study (issue [6]): per run its cost (wall time,
/// particle-steps/s), its values and their errors against the reference job, the Pareto front
/// of (wall time, error) per quantity; and the stability map of its contact model.

#include <boost/json/value.hpp>
#include <string>
#include <vector>

#include "granular/schema/SpeedAccuracy.hpp"
#include "granular/schema/Store.hpp"

namespace granular::server {

/// Relative speed of the binary collisions whose restitution each run reports [d/tau].
inline constexpr double kRestitutionProbeSpeed = 1.0;

/// The runs of a speed-accuracy study, read from the store: reference first, then the dt series
/// (coarse to fine), then the kn series. Runs without a result (queued, running, refused by the
/// engine, stopped by a guard) carry their state and diagnostic and no values.
std::vector<schema::SpeedAccuracyRun> speedAccuracyRuns(schema::Store& store,
                                                        const std::string& studyId);

/// {"quantities", "reference", "noise_floor" (the seed run's errors), "runs": [...]} (DESIGN §5 numbers; errors: relative for phi_bulk,
/// z_mean, beta and mean_overlap, the KS distance of P(f_n) for pfn_ks, and for restitution the
/// mean over 8 contact phases of |e / e_reference - 1|, e_reference the reference run's mean).
/// The restitution is probed for every setting the engine accepts, also where the pour itself
/// was stopped by a runtime guard; a refused setting has none.
boost::json::value speedAccuracyJson(const std::vector<schema::SpeedAccuracyRun>& runs);

/// The stability map for the study's k_n (computed once per k_n and kept).
const schema::StabilityMap& stabilityMapFor(double kn);
boost::json::value stabilityMapJson(const schema::StabilityMap& map);

/// Kolmogorov-Smirnov distance of two densities on the same bins (f: bin centres).
double ksDistance(const std::vector<double>& fa, const std::vector<double>& pa,
                  const std::vector<double>& fb, const std::vector<double>& pb);

/// Marks run.pareto[q] for every quantity: no other run (reference excluded) is at least as
/// fast and as accurate, and better in one (the reference and the seed run are not candidates).
void markParetoFront(std::vector<schema::SpeedAccuracyRun>& runs);

}  // namespace granular::server
