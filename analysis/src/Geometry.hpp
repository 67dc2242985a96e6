#pragma once
// Small geometry shared by the statistics (private to analysis/).

#include <algorithm>
#include <cmath>

#include "granular/schema/Packing.hpp"

namespace granular::analysis {

/// Volume of the part of a sphere of radius r centred at zc between the planes a < b:
/// pi (R^2 t - t^3 / 3) between the clipped relative heights.
inline double sphereSlabVolume(double zc, double r, double a, double b) {
  const double ta = std::clamp(a - zc, -r, r);
  const double tb = std::clamp(b - zc, -r, r);
  auto primitive = [r](double t) { return M_PI * (r * r * t - t * t * t / 3.0); };
  return primitive(tb) - primitive(ta);
}

/// Euclidean length of v.
inline double norm(const schema::Vec3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

}  // namespace granular::analysis
