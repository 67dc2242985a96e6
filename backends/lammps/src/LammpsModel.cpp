#include "granular/lammps/LammpsModel.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <variant>

#include "granular/engine/ContactLaws.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/NumberText.hpp"

namespace granular::lammps {

namespace {

/// How LAMMPS writes one of our contact laws (LAMMPS manual, pair gran/* and fix wall/gran):
/// the style, the factor on every coefficient between two spheres and at a wall (LAMMPS'
/// scale of the contact over ours), and whether fix wall/gran scales a cylinder wall as we do.
/// Left undefined for a law without a mapping, so that adding a law to ContactLawModel does
/// not compile until it has one here.
template <class Law>
struct LammpsLaw;

template <>
struct LammpsLaw<engine::HookeLaw> {
  static constexpr const char* kStyle = "hooke/history";
  static constexpr double kPairFactor = 1.0;
  static constexpr double kWallFactor = 1.0;
  static constexpr bool kSameCylinder = true;
};

/// LAMMPS scales a Hertz contact by sqrt(delta R_i R_j / (R_i + R_j)) = sqrt(delta)/2 between
/// unit spheres and by sqrt(delta R) = sqrt(delta/2) at a flat wall, ours by sqrt(delta/d);
/// on a cylinder fix wall/gran takes the curvature-corrected radius, ours the flat-wall one.
template <>
struct LammpsLaw<engine::HertzLaw> {
  static constexpr const char* kStyle = "hertz/history";
  static constexpr double kPairFactor = 2.0;
  static constexpr double kWallFactor = std::numbers::sqrt2;
  static constexpr bool kSameCylinder = false;
};

/// Calls visit(LammpsLaw<Law>{}) for the law of the spec.
template <class Visitor>
auto visitLammpsLaw(const engine::SceneSpec& spec, Visitor&& visit) {
  return std::visit([&]<class Law>(Law) { return visit(LammpsLaw<Law>{}); },
                    engine::contactLawModel(spec.law));
}

}  // namespace

void checkLammpsCanModel(const engine::SceneSpec& spec) {
  const bool sameCylinder =
      visitLammpsLaw(spec, []<class LawMapping>(LawMapping) { return LawMapping::kSameCylinder; });
  if (spec.scene == schema::SceneKind::Cylinder && !sameCylinder) {
    throw schema::ConfigError(
        "engine", std::string("engine = lammps cannot model a cylinder with law = ") +
                      schema::contactLawName(spec.law) +
                      " identically: LAMMPS fix wall/gran scales it on a cylinder with the "
                      "curvature-corrected radius, ours with the flat-wall one; use law = hooke "
                      "or engine = granular");
  }
  if (spec.periodicZ) {
    throw schema::ConfigError("engine", "engine = lammps needs a base wall (no z-periodic box)");
  }
  if (!spec.baseWall) {
    throw schema::ConfigError("engine", "engine = lammps needs the flat base wall");
  }
}

std::string lammpsModelCommands(const engine::SceneSpec& s, bool hasFrozen, bool wallContacts) {
  struct Mapping {
    const char* style;
    double pair, wall;
  };
  const auto [style, pair, wall] = visitLammpsLaw(s, []<class LawMapping>(LawMapping) {
    return Mapping{LawMapping::kStyle, LawMapping::kPairFactor, LawMapping::kWallFactor};
  });
  auto coefficients = [&](double factor) {
    return schema::formatNumber(factor * s.kn) + ' ' + schema::formatNumber(factor * s.kt) + ' ' +
           schema::formatNumber(factor * s.gammaN) + ' ' + schema::formatNumber(factor * s.gammaT) +
           ' ' + schema::formatNumber(s.mu) + " 1";
  };
  const char* contacts = wallContacts ? " contacts" : "";
  std::ostringstream in;
  in << "neighbor " << schema::formatNumber(s.skin) << " bin\n"
     << "neigh_modify delay 0 every 1 check yes" << (hasFrozen ? " exclude type 2 2" : "") << '\n'
     << "pair_style gran/" << style << ' ' << coefficients(pair) << "\npair_coeff * *\n"
     << "fix integrate mobile nve/sphere\n"
     << "fix weight mobile gravity " << schema::formatNumber(s.gravity) << " vector 0 0 -1\n"
     << (hasFrozen ? "fix base frozen freeze\n" : "") << "fix floor all wall/gran " << style << ' '
     << coefficients(wall) << " zplane 0.0 NULL" << contacts << '\n';
  if (s.scene == schema::SceneKind::Cylinder) {
    in << "fix side all wall/gran " << style << ' ' << coefficients(wall) << " zcylinder "
       << schema::formatNumber(0.5 * s.cylinderDiameter) << contacts << '\n';
  }
  in << "timestep " << schema::formatNumber(s.dt) << '\n';
  return in.str();
}

}  // namespace granular::lammps
