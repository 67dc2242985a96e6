#include "granular/lammps/LammpsModel.hpp"

#include <cmath>
#include <sstream>

#include "granular/schema/ConfigError.hpp"
#include "granular/schema/NumberText.hpp"

namespace granular::lammps {

void checkLammpsCanModel(const engine::SceneSpec& spec) {
  if (spec.scene == schema::SceneKind::Cylinder && spec.law == schema::ContactLaw::Hertz) {
    throw schema::ConfigError(
        "engine", "engine = lammps cannot model a cylinder with Hertz contacts identically: "
                  "LAMMPS fix wall/gran scales Hertz on a cylinder with the curvature-corrected "
                  "radius, ours with the flat-wall one; use law = hooke or engine = granular");
  }
  if (spec.periodicZ) {
    throw schema::ConfigError("engine", "engine = lammps needs a base wall (no z-periodic box)");
  }
  if (!spec.baseWall) {
    throw schema::ConfigError("engine", "engine = lammps needs the flat base wall");
  }
}

std::string lammpsModelCommands(const engine::SceneSpec& s, bool hasFrozen, bool wallContacts) {
  const bool hertz = s.law == schema::ContactLaw::Hertz;
  const double pair = hertz ? 2.0 : 1.0, wall = hertz ? std::sqrt(2.0) : 1.0;
  const char* style = hertz ? "hertz/history" : "hooke/history";
  auto coefficients = [&](double factor) {
    return schema::formatNumber(factor * s.kn) + ' ' + schema::formatNumber(factor * s.kt) + ' ' +
           schema::formatNumber(factor * s.gammaN) + ' ' + schema::formatNumber(factor * s.gammaT) + ' ' +
           schema::formatNumber(s.mu) + " 1";
  };
  const char* contacts = wallContacts ? " contacts" : "";
  std::ostringstream in;
  in << "neighbor " << schema::formatNumber(s.skin) << " bin\n"
     << "neigh_modify delay 0 every 1 check yes" << (hasFrozen ? " exclude type 2 2" : "") << '\n'
     << "pair_style gran/" << style << ' ' << coefficients(pair) << "\npair_coeff * *\n"
     << "fix integrate mobile nve/sphere\n"
     << "fix weight mobile gravity " << schema::formatNumber(s.gravity) << " vector 0 0 -1\n"
     << (hasFrozen ? "fix base frozen freeze\n" : "")
     << "fix floor all wall/gran " << style << ' ' << coefficients(wall) << " zplane 0.0 NULL"
     << contacts << '\n';
  if (s.scene == schema::SceneKind::Cylinder) {
    in << "fix side all wall/gran " << style << ' ' << coefficients(wall) << " zcylinder "
       << schema::formatNumber(0.5 * s.cylinderDiameter) << contacts << '\n';
  }
  in << "timestep " << schema::formatNumber(s.dt) << '\n';
  return in.str();
}

}  // namespace granular::lammps
