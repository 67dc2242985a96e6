/// libFuzzer target: a POST /v1/studies body, as the API hands it to the planner. Any input
/// must either plan or be refused with JsonSyntaxError or schema::ConfigError; any other
/// exception, a crash or a sanitizer report is a bug. No store is needed: planning is pure, and
/// the engine's checks are answered in process (StandInEngine.hpp).

#include <cstddef>
#include <cstdint>
#include <string>

#include "StandInEngine.hpp"
#include "granular/schema/ConfigError.hpp"
#include "jobs/StudyPlanner.hpp"

using namespace granular::server;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const PlannerConfig config = [] {
    PlannerConfig c;
    c.engineVersion = "fuzz";
    c.executors = {"local", "slurm"};
    c.engineChecks = granular::fuzz::standInEngine;
    return c;
  }();
  const std::string body(reinterpret_cast<const char*>(data), size);
  try {
    const StudyPlan plan = planStudyText(body, config);
    static_cast<void>(plan);
  } catch (const JsonSyntaxError&) {
  } catch (const granular::schema::ConfigError&) {
  }
  return 0;
}
