#pragma once
/// The physics mapping between granular and LAMMPS (checked by
/// tests/lammps): the commands that give LAMMPS exactly our contact model, and the scenes
/// it cannot model identically. Facts of the LAMMPS manual (pair gran/*, fix wall/gran,
/// fix freeze); no LAMMPS code.
///
/// - Each law of engine::ContactLawModel has its LAMMPS style and coefficient factors in
///   LammpsModel.cpp (`LammpsLaw`); a law without one does not compile.
/// - Hooke: pair gran/hooke/history kn kt gamma_n gamma_t mu 1 with our numbers as they are.
/// - Hertz: LAMMPS scales the whole contact by sqrt(delta R_i R_j / (R_i + R_j)) = sqrt(delta)/2
///   between unit spheres and by sqrt(delta R) = sqrt(delta/2) at a flat wall, where ours is
///   sqrt(delta/d): every Hertz coefficient is doubled for pairs, multiplied by sqrt(2) at walls.
/// - gamma_t is always passed explicitly (NULL would mean gamma_n/2); kt likewise (NULL: 2/7 kn).
/// - m_eff = m with a wall or a frozen particle: LAMMPS does that for atoms of a `fix freeze`
///   group, so the rough base is type 2 with fix freeze (and no frozen-frozen pairs).

#include <string>

#include "granular/engine/SceneSpec.hpp"

namespace granular::lammps {

/// Particle radius of every scene we build (monodisperse, d = 1); the deck's wall and overlap
/// tests are written for it.
inline constexpr double kParticleRadius = 0.5;

/// Throws schema::ConfigError naming the field when LAMMPS cannot run the scene with our
/// physics: a cylinder with a law whose wall LAMMPS scales otherwise on a cylinder (Hertz: fix
/// wall/gran uses a curvature-corrected radius), a z-periodic test box, or no base wall.
void checkLammpsCanModel(const engine::SceneSpec& spec);

/// The commands from `neighbor` to `timestep` that set up the contact model of `spec`:
/// neighbour skin, pair style, `fix integrate` (nve/sphere on group mobile), `fix weight`
/// (gravity), `fix base` (freeze on group frozen, if `hasFrozen`), `fix floor` (the flat base)
/// and, for a cylinder, `fix side`. With `wallContacts` the wall fixes carry the `contacts`
/// keyword, so that their per-atom array (flag, force by the wall) can be dumped. Groups
/// `mobile` (type 1) and, with frozen particles, `frozen` (type 2) must exist.
std::string lammpsModelCommands(const engine::SceneSpec& spec, bool hasFrozen, bool wallContacts);

}  // namespace granular::lammps
