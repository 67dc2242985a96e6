// granular-worker: runs one job.
//   granular-worker run SPEC.json --out DIR [--analysis FILE] [--checkpoint-every SECONDS]
//   [--lammps] granular-worker probe SPEC.json --out DIR   (a speed-accuracy study's probe job)
//   granular-worker check REQUEST.json          (the engine's checks at a study's submission)
// writes DIR/result.json, DIR/particles.csv, DIR/contacts.csv, DIR/plots/ (with --lammps also
// DIR/packing.data, DIR/particles.dump, DIR/contacts.dump).
// Exit codes: 0 done, 1 run failed (diagnostic on stderr and in result.json), 2 bad spec or
// usage (a scene LAMMPS cannot model included), 3 interrupted by SIGTERM/SIGINT after writing a
// checkpoint (resumable; a LAMMPS job restarts from the beginning).
// "engine": "lammps" runs the same pour on LAMMPS with MPI (backends/lammps) in DIR/lammps.
// Besides its JSON lines on stdout, the worker keeps DIR/status.json up to date (see
// writeStatus): the daemon's source of truth when the worker ran where it could not watch it
// (Slurm) and the scheduler has forgotten the job.

#include <sys/resource.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <boost/json.hpp>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include <unistd.h>

#include "EngineCommands.hpp"
#include "JobFiles.hpp"
#include "granular/analysis/Analysis.hpp"
#include "granular/analysis/Plots.hpp"
#include "granular/analysis/Warnings.hpp"
#include "granular/engine/Errors.hpp"
#include "granular/engine/LammpsIO.hpp"
#include "granular/engine/Simulation.hpp"
#include "granular/lammps/LammpsBackend.hpp"
#include "granular/lammps/LammpsModel.hpp"
#include "granular/schema/AtomicFile.hpp"
#include "granular/schema/ConfigError.hpp"
#include "granular/schema/JobResultJson.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/LammpsFormat.hpp"
#include "granular/schema/NumberText.hpp"
#include "granular/schema/StatisticsJson.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;

#ifndef GRANULAR_VERSION
#define GRANULAR_VERSION "unknown"
#endif

namespace {

std::atomic<int> g_signal{0};
void onSignal(int sig) { g_signal.store(sig); }

constexpr int kExitFailed = 1;
constexpr int kExitBadSpec = 2;
constexpr int kExitInterrupted = 3;
constexpr int kExitDiskFull = 4;  ///< no space left on device (result.json written if it fitted)

void emit(const json::object& event) { std::cout << json::serialize(event) << '\n' << std::flush; }

/// Least interval between two writes of status.json while the run progresses [s].
constexpr double kStatusEverySeconds = 2.0;

/// Writes DIR/status.json atomically: {"state": "running" | "succeeded" | "failed" |
/// "bad_spec" | "interrupted", "exit_code" (once ended), "step", "steps_max", "fraction",
/// "host", "pid", "updated_at" (Unix seconds)}. Errors are ignored: the status file is advisory
/// next to result.json, which stays the only proof of a finished job.
void writeStatus(const std::string& outDir, const std::string& state, std::int64_t step,
                 std::int64_t stepsMax, std::optional<int> exitCode) {
  if (outDir.empty()) return;
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  json::object status{
      {"state", state},
      {"step", step},
      {"steps_max", stepsMax},
      {"fraction", stepsMax > 0
                       ? std::min(1.0, static_cast<double>(step) / static_cast<double>(stepsMax))
                       : 0.0},
      {"host", host},
      {"pid", static_cast<std::int64_t>(::getpid())},
      {"updated_at",
       std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count()}};
  if (exitCode) status["exit_code"] = *exitCode;
  try {
    std::error_code ec;
    fs::create_directories(outDir, ec);
    server::writeFileAtomically((fs::path(outDir) / "status.json").string(),
                                json::serialize(status) + "\n");
  } catch (const std::exception&) {
  }
}

/// Step counts of the run, for the final status.
std::int64_t g_lastStep = 0;
std::int64_t g_stepsMax = 0;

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
schema::RunModel runModel(const engine::ModelDescription& m, const schema::Statistics& stats) {
  schema::RunModel model;
  model.law = m.law;
  model.friction = m.friction;
  model.tangentialDamping = m.tangentialDamping;
  model.rotation = m.rotation;
  if (m.periodicX) model.boundaries.emplace_back("periodic_x");
  if (m.periodicY) model.boundaries.emplace_back("periodic_y");
  if (m.periodicZ) model.boundaries.emplace_back("periodic_z");
  if (m.baseWall) model.boundaries.emplace_back(m.frozen > 0 ? "flat_base_backstop" : "flat_base");
  if (m.frozen > 0) model.boundaries.emplace_back("rough_base");
  if (m.cylinderWall) model.boundaries.emplace_back("cylinder_wall");
  model.mobile = static_cast<std::int64_t>(m.mobile);
  model.frozen = static_cast<std::int64_t>(m.frozen);
  model.dt = m.dt;
  model.criticalTimeStep = m.criticalTimeStep;
  for (const auto& [name, value] : schema::statisticsBlockToJson(stats)) {
    model.statistics.emplace_back(name);
  }
  return model;
}

/// Peak resident memory [bytes] of this process, or of its largest waited-for child (LAMMPS
/// runs as one), from getrusage; 0 when unavailable.
std::int64_t peakResidentBytes(bool children) {
  struct rusage usage {};
  if (::getrusage(children ? RUSAGE_CHILDREN : RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<std::int64_t>(usage.ru_maxrss) * 1024;  // Linux reports KiB
}

/// The run block of our engine's run (its model is added with the statistics).
schema::RunRecord granularRunRecord(const engine::RunMetrics& m) {
  schema::RunRecord r;
  r.steps = m.steps;
  r.wallSeconds = m.wallSeconds;
  r.particleStepsPerSecond = m.particleStepsPerSecond;
  r.threads = m.threads;
  r.engineVersion = GRANULAR_ENGINE_VERSION;
  r.engine = schema::EngineKind::Granular;
  r.neighbourBuilds = m.neighbourBuilds;
  r.fusedSteps = m.fusedSteps;
  return r;
}

/// The run block of a LAMMPS run of `n` mobile particles.
schema::RunRecord lammpsRunRecord(const lammps::LammpsRun& run, std::int64_t n) {
  schema::RunRecord r;
  r.steps = run.steps;
  r.wallSeconds = run.wallSeconds;
  r.particleStepsPerSecond =
      run.wallSeconds > 0.0
          ? static_cast<double>(n) * static_cast<double>(run.steps) / run.wallSeconds
          : 0.0;
  r.threads = run.ranks;
  r.engineVersion = GRANULAR_ENGINE_VERSION;
  r.engine = schema::EngineKind::Lammps;
  r.lammps.mpiRanks = run.ranks;
  r.lammps.lammpsVersion = run.lammpsVersion;
  r.lammps.command = run.command;
  return r;
}

/// What LAMMPS ran: gran/{hooke,hertz}/history always keeps tangential histories and
/// nve/sphere always integrates spins; the boundaries are the scene's.
engine::ModelDescription lammpsModel(const engine::SceneSpec& scene, std::size_t frozen) {
  engine::ModelDescription model;
  model.law = scene.law;
  model.friction = scene.mu != 0.0;
  model.tangentialDamping = model.friction && scene.gammaT != 0.0;
  model.rotation = true;
  model.periodicX = model.periodicY = scene.scene != schema::SceneKind::Cylinder;
  model.baseWall = scene.baseWall && !scene.periodicZ;
  model.cylinderWall = scene.scene == schema::SceneKind::Cylinder;
  model.mobile = static_cast<std::size_t>(scene.n);
  model.frozen = frozen;
  model.dt = scene.dt;
  model.criticalTimeStep = engine::criticalTimeStep(scene);
  return model;
}

/// The result tables (with --lammps, its LAMMPS files too); none is left by a failed run.
constexpr const char* kTableFiles[] = {"particles.csv", "contacts.csv", "packing.data",
                                       "particles.dump", "contacts.dump"};

/// --lammps: the packing as LAMMPS and OVITO read it (the lines the HTTP API serves for
/// ?format=lammps|lammps-data): a data file whose box reaches the highest particle top, and one
/// dump frame each of the particles and the contacts at the run's last step.
void writeLammpsFiles(const schema::Packing& packing, std::int64_t step,
                      const std::string& outDir) {
  std::ostringstream data, atoms, contacts;
  engine::writeLammpsData(packing, data, packing.cell.baseZ, schema::lammpsTop(packing));
  engine::writeLammpsAtomsDump(packing, step, atoms);
  engine::writeLammpsContactsDump(packing, step, contacts);
  server::writeFileAtomically((fs::path(outDir) / "packing.data").string(), data.str());
  server::writeFileAtomically((fs::path(outDir) / "particles.dump").string(), atoms.str());
  server::writeFileAtomically((fs::path(outDir) / "contacts.dump").string(), contacts.str());
}

/// A job's inputs, read and checked once: the spec, the analysis options and the scene.
struct JobInputs {
  schema::JobSpec job;
  analysis::AnalysisConfig config;
  engine::SceneSpec scene;
};

/// Reads the spec (and the analysis options) and checks that the engine can run it; throws
/// schema::ConfigError naming the field.
JobInputs readJobInputs(const std::string& specPath, const std::string& analysisPath) {
  JobInputs in;
  in.job = schema::jobSpecFromJsonText(readFile(specPath));
  if (!analysisPath.empty()) {
    boost::system::error_code ec;
    const json::value a = json::parse(readFile(analysisPath), ec);
    if (ec) throw schema::ConfigError("analysis", "the analysis file is not valid JSON");
    in.config = server::analysisConfigFromJson(a);
  }
  in.scene = engine::sceneSpecFromJob(in.job);
  engine::validateScene(in.scene);
  if (in.job.engine == schema::EngineKind::Lammps) lammps::checkLammpsCanModel(in.scene);
  // F(r) and g(r) need r_max <= half the smallest periodic length
  if (in.job.scene != schema::SceneKind::Cylinder) {
    in.config.rMax = std::min(in.config.rMax, 0.5 * std::min(in.job.box[0], in.job.box[1]) - 1e-9);
  }
  return in;
}

void emitProgress(const engine::Progress& p) {
  emit({{"event", "progress"},
        {"step", p.step},
        {"steps_max", p.stepsMax},
        {"time", p.time},
        {"ke", p.kineticPerParticle},
        {"particle_steps_per_s", p.particleStepsPerSecond},
        {"fraction",
         std::min(1.0, static_cast<double>(p.step) /
                           static_cast<double>(std::max<std::int64_t>(p.stepsMax, 1)))}});
}

/// One job run in its directory: pour and settle on either engine, then the results.
class JobRunner {
 public:
  JobRunner(JobInputs inputs, const std::string& outDir, double checkpointSeconds, bool lammpsFiles)
      : m_in(std::move(inputs)),
        m_outDir(outDir),
        m_checkpointPath((fs::path(outDir) / "checkpoint.bin").string()),
        m_fingerprint(schema::canonicalJson(m_in.job) + "|" + GRANULAR_ENGINE_VERSION),
        m_checkpointSeconds(checkpointSeconds),
        m_lammpsFiles(lammpsFiles),
        m_progressEvery(std::max<std::int64_t>(
            100,
            std::min<std::int64_t>(10000, 2'000'000 / std::max<std::int64_t>(m_in.job.n, 1)))) {}

  /// Runs the job; returns the worker's exit code.
  int run() {
    try {
      return m_in.job.engine == schema::EngineKind::Lammps ? runLammps() : runGranular();
    } catch (const engine::SimulationError& e) {
      return fail("simulation_error", e.what(), e.step(), e.particle());
    } catch (const lammps::LammpsError& e) {
      return fail(e.code(), e.what(), std::nullopt, std::nullopt);
    } catch (const schema::ConfigError& e) {
      return badSpec(e);
    } catch (const std::exception& e) {
      // a write that found the disk full (the errno survives in the message): disk_full
      if (schema::isNoSpaceError(e)) {
        return fail("disk_full", schema::noSpaceMessage(e.what()), std::nullopt, std::nullopt);
      }
      return fail("internal_error", e.what(), std::nullopt, std::nullopt);
    }
  }

 private:
  std::int64_t stepsMax() const {
    return static_cast<std::int64_t>(std::ceil(m_in.job.settle.maxTime / m_in.job.dt));
  }

  /// status.json follows a run at most every kStatusEverySeconds (the Slurm executor and a
  /// restarted daemon read it), for either engine.
  void followStatus(const engine::Progress& p, std::chrono::steady_clock::time_point now) {
    if (std::chrono::duration<double>(now - m_lastStatus).count() >= kStatusEverySeconds) {
      writeStatus(m_outDir, "running", p.step, p.stepsMax, std::nullopt);
      m_lastStatus = now;
    }
  }

  /// The same pour on LAMMPS (MPI ranks = threads) in DIR/lammps; no checkpoint.
  int runLammps() {
    const std::int64_t steps = stepsMax();
    emit({{"event", "started"},
          {"step", 0},
          {"steps_max", steps},
          {"particles", m_in.job.n},
          {"engine", "lammps"}});
    lammps::LammpsCallbacks callbacks;
    callbacks.progressEvery = m_progressEvery;
    callbacks.cancelled = [] { return g_signal.load() != 0; };
    g_stepsMax = steps;
    m_lastStatus = std::chrono::steady_clock::now();
    writeStatus(m_outDir, "running", 0, steps, std::nullopt);
    callbacks.progress = [&](const engine::Progress& p) {
      emitProgress(p);
      g_lastStep = p.step;
      followStatus(p, std::chrono::steady_clock::now());
    };
    const lammps::LammpsRun run =
        lammps::runLammpsPour(m_in.scene, (fs::path(m_outDir) / "lammps").string(), callbacks);
    if (run.end == engine::RunEnd::Cancelled) {
      emit({{"event", "interrupted"}, {"step", 0}});
      std::cerr << "granular-worker: interrupted by signal " << g_signal.load()
                << "; LAMMPS stopped (a LAMMPS job restarts from the beginning)\n";
      return kExitInterrupted;
    }
    return writeResults(run.packing, settleOutcome(run.end, run.time, run.frozen),
                        lammpsRunRecord(run, m_in.job.n), lammpsModel(m_in.scene, run.frozen));
  }

  /// Our engine: resumed from the checkpoint when there is a valid one, else poured afresh.
  engine::Simulation startSimulation() {
    if (fs::exists(m_checkpointPath)) {
      try {
        engine::Simulation sim = engine::Simulation::restore(m_checkpointPath, m_fingerprint);
        emit({{"event", "resumed"}, {"step", sim.stepCount()}});
        return sim;
      } catch (const std::exception& e) {
        std::cerr << "granular-worker: ignoring checkpoint (" << e.what() << "); starting afresh\n";
      }
    }
    return engine::Simulation::pour(m_in.scene);
  }

  int runGranular() {
    std::optional<engine::Simulation> sim;
    sim.emplace(startSimulation());
    emit({{"event", "started"},
          {"step", sim->stepCount()},
          {"steps_max", stepsMax()},
          {"particles", m_in.job.n}});
    g_lastStep = sim->stepCount();
    g_stepsMax = stepsMax();
    writeStatus(m_outDir, "running", g_lastStep, g_stepsMax, std::nullopt);
    auto lastCheckpoint = std::chrono::steady_clock::now();
    m_lastStatus = lastCheckpoint;
    engine::RunCallbacks callbacks;
    callbacks.progressEvery = m_progressEvery;
    callbacks.cancelled = [] { return g_signal.load() != 0; };
    callbacks.progress = [&](const engine::Progress& p) {
      emitProgress(p);
      const auto now = std::chrono::steady_clock::now();
      g_lastStep = p.step;
      followStatus(p, now);
      if (m_checkpointSeconds > 0 &&
          std::chrono::duration<double>(now - lastCheckpoint).count() >= m_checkpointSeconds) {
        sim->checkpoint(m_checkpointPath, m_fingerprint);
        emit({{"event", "checkpoint"}, {"step", p.step}});
        lastCheckpoint = now;
      }
    };
    const engine::RunEnd end = sim->run(callbacks);
    g_lastStep = sim->stepCount();
    if (end == engine::RunEnd::Cancelled) {
      sim->checkpoint(m_checkpointPath, m_fingerprint);
      emit({{"event", "checkpoint"}, {"step", sim->stepCount()}});
      emit({{"event", "interrupted"}, {"step", sim->stepCount()}});
      std::cerr << "granular-worker: interrupted by signal " << g_signal.load() << " at step "
                << sim->stepCount() << "; checkpoint written\n";
      return kExitInterrupted;
    }
    const engine::RunMetrics metrics = sim->metrics();
    return writeResults(sim->packing(), settleOutcome(end, metrics.time, sim->frozenCount()),
                        granularRunRecord(metrics), sim->model());
  }

  static schema::SettleOutcome settleOutcome(engine::RunEnd end, double time, std::size_t frozen) {
    schema::SettleOutcome s;
    s.settled = engine::isSettled(end);
    s.criterion = engine::runEndName(end);
    s.time = time;
    s.frozen = static_cast<std::int64_t>(frozen);
    return s;
  }

  /// The warnings of a run: it did not settle, then those of its statistics (mu: the job's
  /// friction).
  static std::vector<std::string> runWarnings(const schema::SettleOutcome& settle,
                                              const schema::Statistics& stats, double mu) {
    std::vector<std::string> out;
    if (!settle.settled) {
      // the time is steps * dt: rounded to 1e-6 tau, 56.8 rather than 56.800000000000004
      const double shown = std::round(settle.time * 1e6) / 1e6;
      out.push_back("not settled: the run ended on " + settle.criterion +
                    " at t = " + schema::formatNumber(shown) + " before a settle criterion held");
    }
    for (std::string& w : analysis::statisticsWarnings(stats, mu)) out.push_back(std::move(w));
    return out;
  }

  /// The results: tables, statistics, pictures; result.json last.
  int writeResults(const schema::Packing& packing, const schema::SettleOutcome& settle,
                   schema::RunRecord run, const engine::ModelDescription& model) {
    // measured before the analysis: what holding and stepping the particles took
    const std::int64_t peak = peakResidentBytes(run.engine == schema::EngineKind::Lammps);
    if (peak > 0) {
      run.peakMemoryBytes = peak;
      if (!packing.particles.empty()) {
        run.bytesPerParticle =
            static_cast<double>(peak) / static_cast<double>(packing.particles.size());
      }
    }
    emit({{"event", "analysing"}, {"contacts", packing.contacts.size()}});
    schema::JobResult result;
    result.succeeded = true;
    result.params = m_in.job;
    result.statistics = analysis::analyse(packing, m_in.config);
    server::writeParticlesCsv(packing, (fs::path(m_outDir) / "particles.csv").string());
    server::writeContactsCsv(packing, (fs::path(m_outDir) / "contacts.csv").string());
    if (m_lammpsFiles) writeLammpsFiles(packing, run.steps, m_outDir);
    fs::create_directories(fs::path(m_outDir) / "plots");
    for (const analysis::Picture& picture :
         analysis::drawPlots(packing, result.statistics, m_in.config)) {
      server::writeFileAtomically((fs::path(m_outDir) / "plots" / (picture.name + ".svg")).string(),
                                  picture.svg);
    }
    result.packing.scalars = result.statistics.packing;
    result.packing.settle = settle;
    result.warnings = runWarnings(settle, result.statistics, m_in.job.mu);
    run.model = runModel(model, result.statistics);
    result.run = std::move(run);
    server::writeFileAtomically((fs::path(m_outDir) / "result.json").string(),
                                schema::jobResultText(result));
    fs::remove(m_checkpointPath);
    emit({{"event", "done"}, {"state", "succeeded"}, {"step", result.run.steps}});
    return 0;
  }

  /// A failed run: no tables, result.json with the error (when it can be written; a disk-full
  /// run exits kExitDiskFull either way).
  int fail(const std::string& code, const std::string& message, std::optional<std::int64_t> step,
           std::optional<std::int64_t> particle) {
    std::cerr << "granular-worker: run failed: " << message << '\n';
    schema::JobResult result;
    result.params = m_in.job;
    result.error = {code, message, step, particle};
    std::error_code ignored;
    for (const char* name : kTableFiles) fs::remove(fs::path(m_outDir) / name, ignored);
    const int exitCode = code == "disk_full" ? kExitDiskFull : kExitFailed;
    try {
      server::writeFileAtomically((fs::path(m_outDir) / "result.json").string(),
                                  schema::jobResultText(result));
    } catch (const std::exception& e) {
      std::cerr << "granular-worker: cannot write result.json: " << e.what() << '\n';
      emit({{"event", "done"}, {"state", "failed"}});
      return schema::isNoSpaceError(e) ? kExitDiskFull : exitCode;
    }
    emit({{"event", "done"}, {"state", "failed"}});
    return exitCode;
  }

  JobInputs m_in;
  std::string m_outDir;
  std::string m_checkpointPath;
  std::string m_fingerprint;
  double m_checkpointSeconds;
  bool m_lammpsFiles;
  std::int64_t m_progressEvery;
  std::chrono::steady_clock::time_point m_lastStatus = std::chrono::steady_clock::now();
};

int runJob(const std::string& specPath, const std::string& outDir, const std::string& analysisPath,
           double checkpointSeconds, bool lammpsFiles) {
  JobInputs inputs;
  try {
    inputs = readJobInputs(specPath, analysisPath);
  } catch (const schema::ConfigError& e) {
    return badSpec(e);
  }
  try {
    fs::create_directories(outDir);
  } catch (const fs::filesystem_error& e) {
    std::cerr << "granular-worker: " << schema::noSpaceMessage(e.what()) << '\n';
    return schema::isNoSpaceError(e) ? kExitDiskFull : kExitFailed;
  }
  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);
  JobRunner runner(std::move(inputs), outDir, checkpointSeconds, lammpsFiles);
  return runner.run();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granular-worker: runs one packing job and writes its results"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("granular-worker ") + GRANULAR_VERSION +
                                        " (engine " + GRANULAR_ENGINE_VERSION + ")");
  std::string spec, out, analysisFile;
  double checkpointSeconds = 30.0;
  bool lammpsFiles = false;
  CLI::App* run = app.add_subcommand("run", "pour, settle and analyse one job")->fallthrough();
  run->add_option("spec", spec, "job spec JSON (a study's base block with sweep values)")
      ->required();
  run->add_option("--out", out, "job directory (results, checkpoint)")->required();
  run->add_option("--analysis", analysisFile, "analysis options JSON (a study's analysis block)");
  run->add_option("--checkpoint-every", checkpointSeconds,
                  "seconds between checkpoints (0: only on signal)")
      ->check(CLI::NonNegativeNumber);
  run->add_flag("--lammps", lammpsFiles,
                "also write the packing for LAMMPS and OVITO: packing.data (read_data, atom_style "
                "sphere), particles.dump (dump custom) and contacts.dump (dump local)");
  run->footer(
      "Example: granular-worker run spec.json --out jobs/1\n"
      "Exit codes: 0 done, 1 run failed, 2 bad spec, 3 interrupted (checkpoint written), 4 no "
      "space left on device");
  std::string request;
  CLI::App* check = app.add_subcommand("check", "validate job specs and measure collision times");
  check->add_option("request", request, "check request JSON (see EngineCommands.hpp)")->required();
  CLI::App* probe = app.add_subcommand("probe", "restitution probes and stability map of a study");
  probe->add_option("spec", spec, "probe spec JSON (a probe job's params)")->required();
  probe->add_option("--out", out, "job directory (result.json, plots/)")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadSpec;
  }
  if (check->parsed()) return server::runCheckCommand(request);
  const int code = probe->parsed()
                       ? server::runProbeCommand(spec, out)
                       : runJob(spec, out, analysisFile, checkpointSeconds, lammpsFiles);
  const char* state = code == 0                  ? "succeeded"
                      : code == kExitFailed      ? "failed"
                      : code == kExitBadSpec     ? "bad_spec"
                      : code == kExitInterrupted ? "interrupted"
                      : code == kExitDiskFull    ? "disk_full"
                                                 : "failed";
  writeStatus(out, state, g_lastStep, g_stepsMax, code);
  return code;
}
