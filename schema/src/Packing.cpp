#include "granular/schema/Packing.hpp"

#include <algorithm>

namespace granular::schema {

void sortContacts(std::vector<Contact>& contacts) {
  std::sort(contacts.begin(), contacts.end(), [](const Contact& a, const Contact& b) {
    if (a.i != b.i) return a.i < b.i;
    if (a.kind != b.kind) return a.kind < b.kind;
    if (a.j != b.j) return a.j < b.j;
    return a.wall < b.wall;
  });
}

bool parseSceneKind(const std::string& name, SceneKind& out) {
  if (name == "periodic-flat") {
    out = SceneKind::PeriodicFlat;
  } else if (name == "periodic-rough") {
    out = SceneKind::PeriodicRough;
  } else if (name == "cylinder") {
    out = SceneKind::Cylinder;
  } else {
    return false;
  }
  return true;
}

const char* sceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::PeriodicFlat:
      return "periodic-flat";
    case SceneKind::PeriodicRough:
      return "periodic-rough";
    case SceneKind::Cylinder:
      return "cylinder";
  }
  return "?";
}

const char* contactKindName(ContactKind kind) {
  switch (kind) {
    case ContactKind::ParticleParticle:
      return "pp";
    case ContactKind::ParticleFrozen:
      return "pf";
    case ContactKind::ParticleWall:
      return "pw";
  }
  return "?";
}

const char* wallKindName(WallKind kind) {
  switch (kind) {
    case WallKind::None:
      return "";
    case WallKind::Base:
      return "base";
    case WallKind::Cylinder:
      return "cylinder";
  }
  return "?";
}

std::size_t Packing::mobileCount() const {
  return static_cast<std::size_t>(std::count_if(particles.begin(), particles.end(),
                                                [](const Particle& p) { return !p.frozen; }));
}

}  // namespace granular::schema
