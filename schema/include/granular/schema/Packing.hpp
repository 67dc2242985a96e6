#pragma once
/// The Packing value type: the engine's output and the analysis' only input.
/// Units: particle diameter d = 1, mass m = 1, gravity g = 1, time tau = sqrt(d/g).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace granular::schema {

/// A 3-vector of doubles; plain data so that the type stays free of any maths library.
using Vec3 = std::array<double, 3>;

/// Geometry of the simulation cell a packing was made in.
enum class SceneKind { PeriodicFlat, PeriodicRough, Cylinder };

/// Parses "periodic-flat" | "periodic-rough" | "cylinder"; returns false on anything else.
bool parseSceneKind(const std::string& name, SceneKind& out);
/// The spec name of a scene ("periodic-flat", ...).
const char* sceneKindName(SceneKind kind);

/// One sphere. Frozen particles (the rough base) take part in contacts but never move.
struct Particle {
  std::int64_t id = 0;  ///< stable identity, 0..N-1 mobile first, then frozen ones
  Vec3 position{};      ///< centre [d]
  Vec3 velocity{};      ///< [d/tau]
  Vec3 spin{};          ///< angular velocity [1/tau]
  double radius = 0.5;  ///< [d]
  double mass = 1.0;    ///< [m]
  bool frozen = false;
};

/// Which partner a contact has.
enum class ContactKind : std::uint8_t {
  ParticleParticle,  ///< "pp": two mobile particles
  ParticleFrozen,    ///< "pf": a mobile particle and a frozen base particle
  ParticleWall       ///< "pw": a mobile particle and the flat base or the cylinder wall
};

/// Which wall a particle-wall contact touches (None for the other kinds).
enum class WallKind : std::uint8_t { None, Base, Cylinder };

/// CSV/JSON name of a contact kind: "pp", "pf", "pw".
const char* contactKindName(ContactKind kind);
/// "base", "cylinder" or "" (None).
const char* wallKindName(WallKind kind);

/// One contact at the end of the run. Forces are those acting on particle i:
/// normalForce = f(delta/d) (k_n delta n - m_eff gamma_n v_n), tangentialForce likewise
/// (the reference paper's contact model), evaluated from the final state without advancing the
/// spring.
struct Contact {
  std::int64_t i = 0;   ///< mobile particle id
  std::int64_t j = -1;  ///< partner id; -1 for a wall contact
  ContactKind kind = ContactKind::ParticleParticle;
  WallKind wall = WallKind::None;
  Vec3 normalForce{};      ///< F_n on i [m g]
  Vec3 tangentialForce{};  ///< F_t on i [m g]
  Vec3 point{};            ///< contact point (middle of the overlap; on the wall surface) [d]
  Vec3 normal{};           ///< unit vector from j (or the wall) towards i
  double overlap = 0.0;    ///< delta [d]
};

/// Puts contacts in the order every engine reports them: by i, then kind, partner j, wall.
void sortContacts(std::vector<Contact>& contacts);

/// The cell a packing lives in.
struct Cell {
  SceneKind scene = SceneKind::PeriodicFlat;
  double lx = 0.0;                ///< periodic length in x [d] (periodic scenes)
  double ly = 0.0;                ///< periodic length in y [d] (periodic scenes)
  double cylinderDiameter = 0.0;  ///< D [d] (cylinder scene; axis at x = y = 0)
  double baseZ = 0.0;             ///< height of the flat base plane [d]
  double roughBaseTop = 0.0;      ///< highest top of a frozen base particle [d] (rough scene)
};

/// A packing: particles, contacts, and what the analysis needs to interpret them.
struct Packing {
  Cell cell;
  std::vector<Particle> particles;  ///< ordered by id
  std::vector<Contact> contacts;    ///< pp, pf and pw contacts
  double gravity = 1.0;             ///< g [d/tau^2], along -z
  double friction = 0.0;            ///< mu of the run (Coulomb-limit statistics)
  double particleMass = 1.0;        ///< m of the mobile particles (partial set: F_n < m g)

  /// Number of mobile (not frozen) particles.
  std::size_t mobileCount() const;
};

}  // namespace granular::schema
