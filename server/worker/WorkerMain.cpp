// granular-worker: runs one job (DESIGN §5 "Worker").
//   granular-worker run SPEC.json --out DIR [--analysis FILE] [--checkpoint-every SECONDS]
// Exit codes: 0 done, 1 run failed (diagnostic on stderr and in result.json), 2 bad spec or
// usage, 3 interrupted by SIGTERM/SIGINT after writing a checkpoint (resumable).

#include <CLI/CLI.hpp>
#include <atomic>
#include <boost/json.hpp>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "JobFiles.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/engine/Errors.hpp"
#include "granular/engine/Simulation.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;

namespace {

std::atomic<int> g_signal{0};
void onSignal(int sig) { g_signal.store(sig); }

constexpr int kExitFailed = 1;
constexpr int kExitBadSpec = 2;
constexpr int kExitInterrupted = 3;

void emit(const json::object& event) {
  std::cout << json::serialize(event) << '\n' << std::flush;
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw schema::ConfigError("", "cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int badSpec(const schema::ConfigError& e) {
  std::cerr << "granular-worker: bad spec";
  if (!e.field().empty()) std::cerr << ": field " << e.field();
  std::cerr << ": " << e.what() << '\n';
  return kExitBadSpec;
}

/// run.model: the model the engine integrated (asked of the simulation, not of the spec) and
/// the statistics that were computed (the blocks present in the result).
json::object modelBlock(const engine::ModelDescription& m, const json::object& statistics) {
  json::array boundaries;
  if (m.periodicX) boundaries.emplace_back("periodic_x");
  if (m.periodicY) boundaries.emplace_back("periodic_y");
  if (m.periodicZ) boundaries.emplace_back("periodic_z");
  if (m.baseWall) boundaries.emplace_back(m.frozen > 0 ? "flat_base_backstop" : "flat_base");
  if (m.frozen > 0) boundaries.emplace_back("rough_base");
  if (m.cylinderWall) boundaries.emplace_back("cylinder_wall");
  json::array computed;
  for (const auto& [name, value] : statistics) computed.emplace_back(name);
  return {{"law", schema::contactLawName(m.law)},
          {"friction", m.friction},
          {"tangential_damping", m.tangentialDamping},
          {"rotation", m.rotation},
          {"kernel", std::string(schema::contactLawName(m.law)) +
                         (m.friction ? (m.tangentialDamping ? "/friction/tangential-damping"
                                                            : "/friction")
                                     : "/frictionless")},
          {"boundaries", boundaries},
          {"mobile", m.mobile},
          {"frozen", m.frozen},
          {"dt", m.dt},
          {"critical_dt", m.criticalTimeStep},
          {"statistics", computed}};
}

json::object runBlock(const engine::RunMetrics& m) {
  return {{"steps", m.steps},
          {"wall_s", m.wallSeconds},
          {"particle_steps_per_s", m.particleStepsPerSecond},
          {"threads", m.threads},
          {"engine_version", GRANULAR_ENGINE_VERSION},
          {"neighbour_builds", m.neighbourBuilds}};
}

int runJob(const std::string& specPath, const std::string& outDir, const std::string& analysisPath,
           double checkpointSeconds) {
  schema::JobSpec job;
  analysis::AnalysisConfig config;
  engine::SceneSpec scene;
  try {
    job = schema::jobSpecFromJsonText(readFile(specPath));
    if (!analysisPath.empty()) {
      boost::system::error_code ec;
      const json::value a = json::parse(readFile(analysisPath), ec);
      if (ec) throw schema::ConfigError("analysis", "the analysis file is not valid JSON");
      config = server::analysisConfigFromJson(a);
    }
    scene = engine::sceneSpecFromJob(job);
    engine::validateScene(scene);
  } catch (const schema::ConfigError& e) {
    return badSpec(e);
  }
  // F(r) and g(r) need r_max <= half the smallest periodic length
  if (job.scene != schema::SceneKind::Cylinder) {
    config.rMax = std::min(config.rMax, 0.5 * std::min(job.box[0], job.box[1]) - 1e-9);
  }

  fs::create_directories(outDir);
  const std::string checkpointPath = (fs::path(outDir) / "checkpoint.bin").string();
  const std::string fingerprint = schema::canonicalJson(job) + "|" + GRANULAR_ENGINE_VERSION;
  const json::value params = schema::toJson(job);

  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);

  auto fail = [&](const std::string& code, const std::string& message, std::int64_t step,
                  std::int64_t particle) {
    std::cerr << "granular-worker: run failed: " << message << '\n';
    json::object error{{"code", code}, {"message", message}};
    if (step >= 0) error["step"] = step;
    if (particle >= 0) error["particle"] = particle;
    json::object result{{"state", "failed"}, {"params", params}, {"error", error}};
    for (const char* name : {"particles.csv", "contacts.csv"}) fs::remove(fs::path(outDir) / name);
    server::writeFileAtomically((fs::path(outDir) / "result.json").string(), json::serialize(result));
    emit({{"event", "done"}, {"state", "failed"}});
    return kExitFailed;
  };

  try {
    std::optional<engine::Simulation> sim;
    if (fs::exists(checkpointPath)) {
      try {
        sim.emplace(engine::Simulation::restore(checkpointPath, fingerprint));
        emit({{"event", "resumed"}, {"step", sim->stepCount()}});
      } catch (const std::exception& e) {
        std::cerr << "granular-worker: ignoring checkpoint (" << e.what() << "); starting afresh\n";
      }
    }
    if (!sim) sim.emplace(engine::Simulation::pour(scene));

    const std::int64_t stepsMax = static_cast<std::int64_t>(std::ceil(job.settle.maxTime / job.dt));
    emit({{"event", "started"}, {"step", sim->stepCount()}, {"steps_max", stepsMax},
          {"particles", job.n}});
    auto lastCheckpoint = std::chrono::steady_clock::now();
    engine::RunCallbacks callbacks;
    callbacks.progressEvery = std::max<std::int64_t>(100, std::min<std::int64_t>(10000, 2'000'000 / std::max<std::int64_t>(job.n, 1)));
    callbacks.cancelled = [] { return g_signal.load() != 0; };
    callbacks.progress = [&](const engine::Progress& p) {
      emit({{"event", "progress"},
            {"step", p.step},
            {"steps_max", p.stepsMax},
            {"time", p.time},
            {"ke", p.kineticPerParticle},
            {"particle_steps_per_s", p.particleStepsPerSecond},
            {"fraction", std::min(1.0, static_cast<double>(p.step) / static_cast<double>(std::max<std::int64_t>(p.stepsMax, 1)))}});
      const auto now = std::chrono::steady_clock::now();
      if (checkpointSeconds > 0 &&
          std::chrono::duration<double>(now - lastCheckpoint).count() >= checkpointSeconds) {
        sim->checkpoint(checkpointPath, fingerprint);
        emit({{"event", "checkpoint"}, {"step", p.step}});
        lastCheckpoint = now;
      }
    };
    const engine::RunEnd end = sim->run(callbacks);
    if (end == engine::RunEnd::Cancelled) {
      sim->checkpoint(checkpointPath, fingerprint);
      emit({{"event", "checkpoint"}, {"step", sim->stepCount()}});
      emit({{"event", "interrupted"}, {"step", sim->stepCount()}});
      std::cerr << "granular-worker: interrupted by signal " << g_signal.load() << " at step "
                << sim->stepCount() << "; checkpoint written\n";
      return kExitInterrupted;
    }

    // results: tables, statistics, pictures; result.json last
    const schema::Packing packing = sim->packing();
    const engine::RunMetrics metrics = sim->metrics();
    emit({{"event", "analysing"}, {"contacts", packing.contacts.size()}});
    const schema::Statistics stats = analysis::analyse(packing, config);
    server::writeParticlesCsv(packing, (fs::path(outDir) / "particles.csv").string());
    server::writeContactsCsv(packing, (fs::path(outDir) / "contacts.csv").string());
    analysis::renderPlots(packing, stats, (fs::path(outDir) / "plots").string(), config);

    json::object packingBlock = schema::toJson(stats.packing);
    packingBlock["settled"] = end == engine::RunEnd::SettledKinetic || end == engine::RunEnd::SettledStructural;
    packingBlock["settle_criterion"] = engine::runEndName(end);
    packingBlock["time"] = metrics.time;
    packingBlock["frozen"] = sim->frozenCount();
    // mean and largest overlap of the contacts between particles (mobile or frozen) [d]
    double overlapSum = 0.0, overlapMax = 0.0;
    std::size_t overlapCount = 0;
    for (const schema::Contact& c : packing.contacts) {
      if (c.kind == schema::ContactKind::ParticleWall) continue;
      overlapSum += c.overlap;
      overlapMax = std::max(overlapMax, c.overlap);
      ++overlapCount;
    }
    packingBlock["mean_overlap"] = overlapCount > 0 ? overlapSum / static_cast<double>(overlapCount) : 0.0;
    packingBlock["max_overlap"] = overlapMax;
    json::object statistics = schema::statisticsBlockToJson(stats);
    json::object run = runBlock(metrics);
    run["model"] = modelBlock(sim->model(), statistics);
    json::object result{{"state", "succeeded"},
                        {"params", params},
                        {"packing", packingBlock},
                        {"run", run},
                        {"statistics", statistics}};
    server::writeFileAtomically((fs::path(outDir) / "result.json").string(), json::serialize(result));
    fs::remove(checkpointPath);
    emit({{"event", "done"}, {"state", "succeeded"}, {"step", metrics.steps}});
    return 0;
  } catch (const engine::SimulationError& e) {
    return fail("simulation_error", e.what(), e.step(), e.particle());
  } catch (const schema::ConfigError& e) {
    return badSpec(e);
  } catch (const std::exception& e) {
    return fail("internal_error", e.what(), -1, -1);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granular-worker: runs one packing job and writes its results"};
  app.require_subcommand(1);
  std::string spec, out, analysisFile;
  double checkpointSeconds = 30.0;
  CLI::App* run = app.add_subcommand("run", "pour, settle and analyse one job")->fallthrough();
  run->add_option("spec", spec, "job spec JSON (a study's base block with sweep values)")->required();
  run->add_option("--out", out, "job directory (results, checkpoint)")->required();
  run->add_option("--analysis", analysisFile, "analysis options JSON (a study's analysis block)");
  run->add_option("--checkpoint-every", checkpointSeconds, "seconds between checkpoints (0: only on signal)")
      ->check(CLI::NonNegativeNumber);
  run->footer("Example: granular-worker run spec.json --out jobs/1\n"
              "Exit codes: 0 done, 1 run failed, 2 bad spec, 3 interrupted (checkpoint written)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadSpec;
  }
  return runJob(spec, out, analysisFile, checkpointSeconds);
}
