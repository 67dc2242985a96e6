#include "granular/schema/JobSpec.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "granular/schema/ConfigError.hpp"
#include "granular/schema/NumberText.hpp"

namespace granular::schema {

#pragma GCC diagnostic push
#pragma GCC diagnostic error "-Wswitch"  // a law without its name does not compile
const char* contactLawName(ContactLaw law) {
  switch (law) {
    case ContactLaw::Hooke:
      return "hooke";
    case ContactLaw::Hertz:
      return "hertz";
  }
  return "unknown";
}
#pragma GCC diagnostic pop

bool parseContactLaw(const std::string& name, ContactLaw& out) {
  if (name == "hooke") {
    out = ContactLaw::Hooke;
  } else if (name == "hertz") {
    out = ContactLaw::Hertz;
  } else {
    return false;
  }
  return true;
}

const char* engineKindName(EngineKind engine) {
  return engine == EngineKind::Granular ? "granular" : "lammps";
}

bool parseEngineKind(const std::string& name, EngineKind& out) {
  if (name == "granular") {
    out = EngineKind::Granular;
  } else if (name == "lammps") {
    out = EngineKind::Lammps;
  } else {
    return false;
  }
  return true;
}

JobSpec JobSpec::resolved() const {
  JobSpec r = *this;
  if (r.kt < 0.0) r.kt = 2.0 / 7.0 * r.kn;
  if (r.gammaT < 0.0) r.gammaT = (r.law == ContactLaw::Hooke) ? 0.0 : r.gammaN;
  return r;
}

namespace {

std::string describe(const char* name, double value, const char* rule) {
  return std::string(name) + " = " + formatNumber(value) + " " + rule;
}

void require(bool ok, const char* field, double value, const char* rule) {
  if (!ok || std::isnan(value)) throw ConfigError(field, describe(field, value, rule));
}

}  // namespace

void JobSpec::validate() const {
  require(n >= 1 && n <= JobLimits::kMaxParticles, "n", static_cast<double>(n),
          "must be in [1, 2000000]");
  if (scene == SceneKind::Cylinder) {
    require(diameter >= JobLimits::kMinBox && diameter <= JobLimits::kMaxBox, "diameter", diameter,
            "must be in [4, 1000]");
  } else {
    for (double l : box) {
      require(l >= JobLimits::kMinBox && l <= JobLimits::kMaxBox, "box", l,
              "must be in [4, 1000] (each side, in particle diameters)");
    }
  }
  require(mu >= 0.0 && mu <= 10.0, "mu", mu, "must be in [0, 10]");
  require(kn > 0.0 && kn <= 1e12, "kn", kn, "must be in (0, 1e12]");
  require(kt >= 0.0 && kt <= 1e12, "kt", kt, "must be in [0, 1e12]");
  require(gammaN >= 0.0 && gammaN <= 1e6, "gamma_n", gammaN, "must be in [0, 1e6]");
  require(gammaT >= 0.0 && gammaT <= 1e6, "gamma_t", gammaT, "must be in [0, 1e6]");
  if (mu > 0.0 && !(kt > 0.0)) throw ConfigError("kt", "kt must be > 0 when mu > 0");
  require(dt > 0.0 && dt <= 1.0, "dt", dt, "must be in (0, 1]");
  require(threads >= 1 && threads <= JobLimits::kMaxThreads, "threads", threads,
          "must be in [1, 256]");
  require(fill >= JobLimits::kMinFill && fill <= JobLimits::kMaxFill, "fill", fill,
          "must be in [0.01, 0.35]");
  require(settle.keRatio > 0.0 && settle.keRatio < 1.0, "settle.ke_ratio", settle.keRatio,
          "must be in (0, 1)");
  require(settle.holdSteps >= 1 && settle.holdSteps <= 100'000'000, "settle.hold_steps",
          static_cast<double>(settle.holdSteps), "must be in [1, 1e8]");
  require(settle.windowSteps >= 100 && settle.windowSteps <= 100'000'000, "settle.window_steps",
          static_cast<double>(settle.windowSteps), "must be in [100, 1e8]");
  require(settle.maxDisplacement > 0.0 && settle.maxDisplacement < 1.0, "settle.max_displacement",
          settle.maxDisplacement, "must be in (0, 1)");
  require(settle.structuralKeRatio > 0.0 && settle.structuralKeRatio < 1.0,
          "settle.structural_ke_ratio", settle.structuralKeRatio, "must be in (0, 1)");
  require(settle.peRatio > 0.0 && settle.peRatio < 1.0, "settle.pe_ratio", settle.peRatio,
          "must be in (0, 1)");
  require(settle.peHoldSteps >= 1 && settle.peHoldSteps <= 100'000'000, "settle.pe_hold_steps",
          static_cast<double>(settle.peHoldSteps), "must be in [1, 1e8]");
  require(settle.maxTime > 0.0 && settle.maxTime <= 1e6, "settle.max_time", settle.maxTime,
          "must be in (0, 1e6] (tau)");
  // the dilute column must fit a sensible height: n pi/6 / (fill * base area)
  const double area = scene == SceneKind::Cylinder
                          ? std::numbers::pi * 0.25 * (diameter - 1.0) * (diameter - 1.0)
                          : box[0] * box[1];
  const double height = static_cast<double>(n) * std::numbers::pi / 6.0 / (fill * area);
  if (height > JobLimits::kMaxColumnHeight) {
    std::ostringstream msg;
    msg << "n = " << n << " needs a dilute column " << height << " d tall at fill " << fill
        << "; the limit is " << JobLimits::kMaxColumnHeight << " d: enlarge the "
        << (scene == SceneKind::Cylinder ? "diameter" : "box") << " or raise fill";
    throw ConfigError("n", msg.str());
  }
}

}  // namespace granular::schema
