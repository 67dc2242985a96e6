#include "granular/lammps/LammpsBackend.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "granular/engine/Errors.hpp"
#include "granular/engine/LammpsIO.hpp"
#include "granular/lammps/LammpsDeck.hpp"
#include "granular/lammps/LammpsModel.hpp"
#include "granular/lammps/LammpsResult.hpp"
#include "granular/schema/AtomicFile.hpp"

namespace granular::lammps {
namespace {

namespace fs = std::filesystem;

/// `key=value` fields of a status line the deck prints ("GRANULAR_END criterion=kinetic step=5").
std::map<std::string, std::string> fieldsOf(const std::string& line) {
  std::map<std::string, std::string> out;
  std::istringstream s(line);
  for (std::string word; s >> word;) {
    const auto eq = word.find('=');
    if (eq != std::string::npos) out[word.substr(0, eq)] = word.substr(eq + 1);
  }
  return out;
}

/// Follows log.lammps as LAMMPS writes it: complete new lines only.
class LogFollower {
 public:
  explicit LogFollower(fs::path path) : m_path(std::move(path)) {}

  template <class Sink>
  void readNew(Sink&& sink) {
    std::ifstream in(m_path, std::ios::binary);
    if (!in) return;
    in.seekg(static_cast<std::streamoff>(m_offset));
    std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::size_t start = 0;
    for (std::size_t nl; (nl = chunk.find('\n', start)) != std::string::npos; start = nl + 1) {
      sink(chunk.substr(start, nl - start));
    }
    m_offset += start;
  }

 private:
  fs::path m_path;
  std::size_t m_offset = 0;
};

/// The first line that says what went wrong in LAMMPS' log or its terminal output.
std::string lammpsErrorLine(const fs::path& dir) {
  for (const char* name : {DeckFiles::kLog, "lammps.out"}) {
    std::ifstream in(dir / name);
    for (std::string line; std::getline(in, line);) {
      if (line.find("ERROR") != std::string::npos) return line;
    }
  }
  std::ifstream in(dir / "lammps.out");
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

engine::RunEnd runEndOf(const std::string& criterion) {
  if (criterion == "kinetic") return engine::RunEnd::SettledKinetic;
  if (criterion == "structural") return engine::RunEnd::SettledStructural;
  if (criterion == "energy") return engine::RunEnd::SettledEnergy;
  if (criterion == "time_limit") return engine::RunEnd::TimeLimit;
  throw LammpsError("lammps_output", "LAMMPS ended with an unknown criterion '" + criterion + "'");
}

}  // namespace

LammpsRun runLammpsPour(const engine::SceneSpec& spec, const std::string& directory,
                        const LammpsCallbacks& callbacks, const LaunchConfig& launch) {
  checkLammpsCanModel(spec);
  const fs::path dir(directory);
  fs::create_directories(dir);
  for (const char* stale :
       {DeckFiles::kLog, DeckFiles::kFinal, DeckFiles::kPairs, DeckFiles::kWalls}) {
    fs::remove(dir / stale);
  }
  LammpsRun result;
  result.ranks = spec.threads;

  // the programs first: a missing one is a clear failure, not a failed exec
  const std::vector<std::string> command =
      launchCommand(launch, spec.threads, DeckFiles::kDeck, DeckFiles::kLog);
  for (const std::string& program : {command.front(), launch.lmp}) {
    if (findExecutable(program).empty()) {
      throw LammpsError("lammps_missing", "cannot find '" + program +
                                              "' (set GRANULAR_LMP, GRANULAR_MPIRUN or "
                                              "GRANULAR_SRUN to the program, or put it on PATH)");
    }
  }
  for (const std::string& word : command) {
    if (!result.command.empty()) result.command += ' ';
    result.command += word;
  }

  // the identical initial column: our pour (validates the spec and the time step)
  const engine::Simulation pour = engine::Simulation::pour(spec);
  const schema::Packing start = pour.packing();
  double top = 0.0;
  for (const auto& q : start.particles) top = std::max(top, q.position[2] + q.radius);
  try {
    std::ostringstream data;
    engine::writeLammpsData(start, data, 0.0, top + 0.25 * top + 5.0);
    schema::writeFileAtomically(dir / DeckFiles::kInitial, data.str());
  } catch (const schema::FileWriteError& e) {
    throw LammpsError("lammps_output", e.what());
  }
  result.frozen = pour.frozenCount();
  DeckOptions options;
  options.mobileCount = pour.mobileCount();
  options.hasFrozen = pour.frozenCount() > 0;
  // the engine's blow-up bound: twice the initial total energy (the column is at rest, above
  // the base) plus a little
  options.energyBound = 2.0 * (pour.kineticEnergy() + pour.potentialEnergy()) +
                        1e-6 * static_cast<double>(std::max<std::size_t>(pour.mobileCount(), 1));
  options.progressEvery = callbacks.progressEvery;
  const Deck deck = settleDeck(spec, options);
  try {
    schema::writeFileAtomically(dir / DeckFiles::kDeck, deck.text);
  } catch (const schema::FileWriteError& e) {
    throw LammpsError("lammps_output", e.what());
  }

  // run it, following the log for progress and the status lines
  LogFollower log(dir / DeckFiles::kLog);
  std::map<std::string, std::string> end, failure;
  std::string version;
  bool written = false;
  auto lastReport = std::chrono::steady_clock::now();
  std::int64_t lastStep = 0;
  auto poll = [&] {
    log.readNew([&](const std::string& line) {
      if (version.empty() && line.rfind("LAMMPS (", 0) == 0) {
        version = line.substr(
            8, line.rfind(')') == std::string::npos ? std::string::npos : line.rfind(')') - 8);
      } else if (line.rfind("GRANULAR_PROGRESS", 0) == 0 && callbacks.progress) {
        const auto f = fieldsOf(line);
        engine::Progress progress;
        progress.step = std::stoll(f.at("step"));
        progress.stepsMax = deck.stepsMax;
        progress.time = static_cast<double>(progress.step) * spec.dt;
        progress.kineticPerParticle = std::stod(f.at("ke"));
        const auto now = std::chrono::steady_clock::now();
        const double seconds = std::chrono::duration<double>(now - lastReport).count();
        progress.particleStepsPerSecond =
            seconds > 0.0 ? static_cast<double>(options.mobileCount) *
                                static_cast<double>(progress.step - lastStep) / seconds
                          : 0.0;
        lastReport = now;
        lastStep = progress.step;
        callbacks.progress(progress);
      } else if (line.rfind("GRANULAR_FAIL", 0) == 0) {
        failure = fieldsOf(line);
      } else if (line.rfind("GRANULAR_END", 0) == 0) {
        end = fieldsOf(line);
      } else if (line.rfind("GRANULAR_WRITTEN", 0) == 0) {
        written = true;
      }
    });
  };
  ProcessOutcome outcome;
  try {
    outcome = runProcess(command, dir.string(), "lammps.out", poll, callbacks.cancelled);
  } catch (const std::runtime_error& e) {
    throw LammpsError("lammps_missing", e.what());
  }
  result.wallSeconds = outcome.wallSeconds;
  result.lammpsVersion = version;
  if (outcome.cancelled) {
    result.end = engine::RunEnd::Cancelled;
    return result;
  }
  if (!failure.empty()) {
    const std::int64_t step = failure.count("step") ? std::stoll(failure["step"]) : -1;
    std::string what =
        failure["code"] == "overlap"
            ? "overlap " + failure["overlap"] + " d exceeds the bound " + failure["bound"] +
                  " d by step " + std::to_string(step) +
                  " (LAMMPS): the springs are too soft for the load or dt is too large"
            : "kinetic energy " + failure["ke"] + " m g d at step " + std::to_string(step) +
                  " exceeds twice the initial total energy (bound " + failure["bound"] +
                  ", LAMMPS): the integration is unstable";
    throw engine::SimulationError(step, -1, what);
  }
  if (outcome.exitCode != 0) {
    std::ostringstream msg;
    msg << "LAMMPS (" << result.command << ") "
        << (outcome.signal != 0 ? "was killed by signal " + std::to_string(outcome.signal)
                                : "exited with status " + std::to_string(outcome.exitCode))
        << ": " << lammpsErrorLine(dir) << " (see " << (dir / DeckFiles::kLog).string() << ")";
    throw LammpsError("lammps_error", msg.str());
  }
  if (!written || end.count("criterion") == 0) {
    throw LammpsError("lammps_output", "LAMMPS ended without writing the final state (see " +
                                           (dir / DeckFiles::kLog).string() + ")");
  }
  result.end = runEndOf(end["criterion"]);
  result.steps = std::stoll(end["step"]);
  result.time = static_cast<double>(result.steps) * spec.dt;
  try {
    result.packing = readLammpsPacking(spec, dir.string());
  } catch (const std::runtime_error& e) {
    throw LammpsError("lammps_output", e.what());
  }
  if (result.packing.mobileCount() != options.mobileCount) {
    throw LammpsError("lammps_output",
                      "LAMMPS returned " + std::to_string(result.packing.mobileCount()) +
                          " mobile particles, expected " + std::to_string(options.mobileCount));
  }
  // the packing is in memory (and goes to particles.csv / contacts.csv): the large state and
  // contact files go, the deck and the log stay (GRANULAR_LAMMPS_KEEP=1 keeps everything)
  const char* keep = std::getenv("GRANULAR_LAMMPS_KEEP");
  if (keep == nullptr || std::string(keep) != "1") {
    for (const char* bulky :
         {DeckFiles::kInitial, DeckFiles::kFinal, DeckFiles::kPairs, DeckFiles::kWalls}) {
      std::error_code ignored;
      fs::remove(dir / bulky, ignored);
    }
  }
  return result;
}

}  // namespace granular::lammps
