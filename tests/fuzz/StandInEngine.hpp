#pragma once
/// The engine's checks for the fuzz targets: every job accepted, and collision times of the
/// Hooke form pi / sqrt(2 kn) (softened copies by 1 / sqrt(f)). The planner asks
/// `granular-worker check`, a child process, at each submission; at thousands of inputs a
/// second the targets answer in process instead. What they fuzz is everything around that
/// answer: the parsing, the limits, the sweep and the series, the speed-accuracy settings.

#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include "jobs/EngineChecks.hpp"

namespace granular::fuzz {

inline server::EngineCheckAnswer standInEngine(
    const std::vector<server::EngineJobCheck>& jobs,
    const std::optional<server::CollisionTimeRequest>& model) {
  server::EngineCheckAnswer answer;
  answer.refusals.resize(jobs.size());
  if (model && model->kn > 0.0) {
    const double t = std::numbers::pi / std::sqrt(2.0 * model->kn);
    answer.collisionTime = t;
    for (const double f : model->knFactors) {
      answer.softenedCollisionTimes.push_back(f > 0.0 ? t / std::sqrt(f) : t);
    }
  }
  return answer;
}

}  // namespace granular::fuzz
