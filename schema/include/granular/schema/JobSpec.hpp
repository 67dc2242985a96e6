#pragma once
/// JobSpec: the parameters of one packing job (the `base` block of a study), with the paper's
/// defaults (Silbert, Grest & Landry 2002, units d = m = g = 1) and the one range check.

#include <array>
#include <cstdint>
#include <string>

#include "granular/schema/Packing.hpp"

namespace granular::schema {

/// Normal contact law: Hooke f(x) = 1 or Hertz f(x) = sqrt(x) (paper Eqs. 1-2).
enum class ContactLaw { Hooke, Hertz };

/// "hooke" | "hertz".
const char* contactLawName(ContactLaw law);
bool parseContactLaw(const std::string& name, ContactLaw& out);

/// Which engine makes the packing: ours (threads), or LAMMPS run with MPI for
/// packings too large for one node. Both start from the same poured column and give the same
/// `Packing`, so every statistic works unchanged.
enum class EngineKind { Granular, Lammps };

/// "granular" | "lammps".
const char* engineKindName(EngineKind engine);
bool parseEngineKind(const std::string& name, EngineKind& out);

/// When a pour counts as settled. Whichever criterion holds first ends the run;
/// the result records which one it was.
struct SettleSpec {
  /// Kinetic criterion: mean kinetic energy per mobile particle below ke_ratio m g d ...
  double keRatio = 1e-8;
  /// ... held for this many consecutive steps.
  std::int64_t holdSteps = 1000;
  /// Structural criterion: over a window of `windowSteps`, no load-bearing mobile particle
  /// moved more than `maxDisplacement` d, the contact network among them did not change, and
  /// the mean kinetic energy per particle stayed below `structuralKeRatio` m g d. Rattlers
  /// (fewer than 3 contacts, iterated) are left out: a caged particle can rock on its
  /// tangential springs (undamped when gamma_t = 0) forever without changing the structure.
  std::int64_t windowSteps = 20000;
  double maxDisplacement = 1e-4;
  double structuralKeRatio = 1e-5;
  /// Energy criterion (the reference paper's: "until the kinetic energy of the system was much
  /// smaller than the potential energy"): the kinetic energy of the mobile particles below
  /// pe_ratio times their potential energy m g (z - z_base) at every kinetic check for
  /// peHoldSteps consecutive steps, once the pile has landed. Being relative, it scales with
  /// the depth of the pile and does not depend on N; a large pile that rocks as a whole on its
  /// undamped tangential springs (gamma_t = 0) settles by it.
  double peRatio = 1e-6;
  std::int64_t peHoldSteps = 50000;
  /// Time limit [tau]; a run that reaches it ends unsettled (settled = false).
  double maxTime = 200.0;
};

/// One job's parameters. Optional physics fields hold NaN / 0 until `resolved()` fills in the
/// paper's defaults, so that an explicit value and a default are told apart only here.
struct JobSpec {
  SceneKind scene = SceneKind::PeriodicRough;
  std::int64_t n = 2000;                  ///< mobile particles
  std::array<double, 2> box{10.0, 10.0};  ///< [Lx, Ly] of periodic scenes [d]
  double diameter = 20.0;                 ///< cylinder diameter D [d]
  ContactLaw law = ContactLaw::Hooke;
  double mu = 0.5;       ///< particle-particle (and wall) friction
  double kn = 2e5;       ///< [m g / d]
  double kt = -1.0;      ///< < 0: 2/7 kn
  double gammaN = 50.0;  ///< [sqrt(g/d)]
  double gammaT = -1.0;  ///< < 0: 0 (Hooke) or gamma_n (Hertz)
  double dt = 1e-4;      ///< [tau]
  std::uint64_t seed = 1;
  /// Cores of the job: engine threads for "granular", MPI ranks for "lammps".
  int threads = 1;
  EngineKind engine = EngineKind::Granular;
  double fill = 0.3;  ///< initial volume fraction of the dilute column
  SettleSpec settle;

  /// A copy with every derived default filled in (kt, gamma_t): the canonical parameters.
  JobSpec resolved() const;
  /// The one range check of a job's parameters (the engine checks only its own invariants:
  /// skin, cell grid, critical time step). Throws ConfigError naming the first field out of
  /// range. Call on a resolved spec.
  void validate() const;
};

/// Named limits of the accepted ranges (documented in the README).
struct JobLimits {
  static constexpr std::int64_t kMaxParticles = 2'000'000;
  static constexpr double kMinBox = 4.0;
  static constexpr double kMaxBox = 1000.0;
  static constexpr double kMinFill = 0.01;
  static constexpr double kMaxFill = 0.35;
  static constexpr double kMaxColumnHeight = 100000.0;
  static constexpr int kMaxThreads = 256;
};

}  // namespace granular::schema
