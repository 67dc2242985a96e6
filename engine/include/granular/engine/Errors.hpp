#pragma once
/// SimulationError: a run that went wrong (NaN, overlap beyond its bound, energy blow-up).

#include <cstdint>
#include <stdexcept>
#include <string>

namespace granular::engine {

/// Thrown out of Simulation::step/run when a cheap invariant check fails; carries the step,
/// the particle involved (-1 if none) and what was seen.
class SimulationError : public std::runtime_error {
 public:
  SimulationError(std::int64_t step, std::int64_t particle, const std::string& what)
      : std::runtime_error(what), m_step(step), m_particle(particle) {}
  std::int64_t step() const noexcept { return m_step; }
  std::int64_t particle() const noexcept { return m_particle; }

 private:
  std::int64_t m_step;
  std::int64_t m_particle;
};

}  // namespace granular::engine
