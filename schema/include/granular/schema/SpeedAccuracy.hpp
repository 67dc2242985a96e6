#pragma once
/// Value types of the speed-accuracy study and of the stability map: computed by
/// the engine (the map) and by the daemon (the study), drawn by analysis/, served as JSON.

#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "granular/schema/JobSpec.hpp"

namespace granular::schema {

/// One probe of the stability map: a setting (law, dt/dt_unit, gamma_n dt) and what the engine
/// did with it.
struct StabilityPoint {
  double dtFraction = 0.0;  ///< dt / dt_unit, dt_unit = 2/omega of the undamped two-body mode
  double gammaDt = 0.0;     ///< gamma_n dt
  bool refused = false;     ///< the engine's validation refuses this dt (dt >= criticalTimeStep)
  /// Binary collision: -v_rel(after)/v_rel(before), its reference value and the relative error
  /// (NaN when the particles did not separate, e.g. overdamped, or the run was stopped).
  double restitution = std::numeric_limits<double>::quiet_NaN();
  double restitutionReference = std::numeric_limits<double>::quiet_NaN();
  double restitutionError = std::numeric_limits<double>::quiet_NaN();
  /// Sustained contact: peak oscillation energy of the last period over that of the first.
  double energyGrowth = std::numeric_limits<double>::quiet_NaN();
  bool stopped = false;           ///< a runtime guard stopped the sustained-contact run
  bool collisionStopped = false;  ///< a runtime guard stopped one of the binary collisions
  std::string diagnostic;         ///< the guard's (or the refusal's) message
};

/// Where, along dt for one gamma_n dt, each property first holds (NaN: nowhere in the range).
struct StabilityBoundaries {
  double gammaDt = 0.0;
  double restitution1 = std::numeric_limits<double>::quiet_NaN();   ///< error reaches 1 %
  double restitution10 = std::numeric_limits<double>::quiet_NaN();  ///< error reaches 10 %
  double energyGrows = std::numeric_limits<double>::quiet_NaN();    ///< energy no longer decays
  double blowUp = std::numeric_limits<double>::quiet_NaN();         ///< a runtime guard stops it
  double refused = std::numeric_limits<double>::quiet_NaN();        ///< validation refuses it
  double analytic = std::numeric_limits<double>::quiet_NaN();       ///< sqrt(1 - gamma dt / 2)
};

/// The map of one contact law.
struct StabilityLaw {
  ContactLaw law = ContactLaw::Hooke;
  double kn = 0.0;
  double dtUnit = 0.0;            ///< 2/omega [tau]
  double referenceOverlap = 0.0;  ///< pre-compression of the sustained contact; Hertz's omega [d]
  double impactSpeed = 1.0;       ///< relative speed of this law's binary collisions [d/tau]
  std::vector<StabilityPoint> points;
  std::vector<StabilityBoundaries> boundaries;  ///< one per gamma_n dt row
};

/// The whole map and how it was measured.
struct StabilityMap {
  double energyThreshold = 1.0;  ///< energyGrowth above this counts as growing
  int periods = 0;               ///< periods of the sustained-contact runs
  double overlapBound = 0.05;    ///< the runtime overlap guard [d]
  std::vector<StabilityLaw> laws;
};

/// The quantities of a speed-accuracy run compared against the reference (in this order).
inline const std::vector<std::string>& speedAccuracyQuantities() {
  static const std::vector<std::string> q = {"phi_bulk", "z_mean",       "beta",
                                             "pfn_ks",   "mean_overlap", "restitution"};
  return q;
}

/// One run of a speed-accuracy study as the aggregate reports it.
struct SpeedAccuracyRun {
  std::string job;
  std::string series;  ///< "dt" | "kn" | "reference"
  double stepsPerCollision = 0.0;
  double knFactor = 1.0;
  double dt = 0.0, kn = 0.0, gammaN = 0.0;
  std::string state;       ///< the job's state
  std::string diagnostic;  ///< why it failed (refusal or runtime guard), if it did
  double wallSeconds = std::numeric_limits<double>::quiet_NaN();
  double particleStepsPerSecond = std::numeric_limits<double>::quiet_NaN();
  std::map<std::string, double> values;  ///< quantity -> value (restitution: binary collision)
  std::map<std::string, double> errors;  ///< quantity -> error against the reference
  std::map<std::string, bool> pareto;    ///< quantity -> on the Pareto front of (wall, error)
};

}  // namespace granular::schema
