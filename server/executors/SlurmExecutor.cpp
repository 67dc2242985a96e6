#include "SlurmExecutor.hpp"

#include "granular/schema/AtomicFile.hpp"

#include <sys/stat.h>

#include <boost/json.hpp>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "Command.hpp"
#include "common/Log.hpp"

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;

namespace {

/// How often a follower looks for new lines in the worker's stdout file.
constexpr auto kTailInterval = std::chrono::milliseconds(500);
/// An adoption reuses a listing at most this old instead of calling squeue again.
constexpr auto kListingReuse = std::chrono::seconds(1);
/// Exit codes above this (up to 128 + 64) are the shell's report of a signal.
constexpr int kShellSignalBase = 128;
constexpr std::size_t kReadChunk = 65536;

constexpr const char* kOutputFile = "worker.out";
constexpr const char* kStatusFile = "status.json";
constexpr const char* kExitCodeFile = "exit_code";
constexpr const char* kScriptFile = "slurm-job.sh";

/// 'text' for /bin/sh.
std::string shellQuote(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string readSmallFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string stringField(const json::object& o, const char* key) {
  const json::value* v = o.if_contains(key);
  return v != nullptr && v->is_string() ? std::string(v->get_string()) : std::string();
}

std::optional<std::int64_t> integerOf(const json::value& v) {
  if (v.is_int64()) return v.get_int64();
  if (v.is_uint64()) return static_cast<std::int64_t>(v.get_uint64());
  if (v.is_double()) return static_cast<std::int64_t>(v.get_double());
  if (v.is_object()) {
    // Slurm 23.11+: {"set": true, "infinite": false, "number": 0}
    const json::object& o = v.get_object();
    const json::value* set = o.if_contains("set");
    const json::value* number = o.if_contains("number");
    if (number != nullptr && (set == nullptr || (set->is_bool() && set->get_bool()))) {
      return integerOf(*number);
    }
  }
  return std::nullopt;
}

/// How a job ended, from its directory and Slurm's last state (empty: Slurm forgot it).
ExitStatus resolveEnd(const fs::path& dir, std::int64_t slurmJobId, const std::string& slurmState) {
  ExitStatus status;
  status.reason = slurmState.empty()
                      ? "Slurm job " + std::to_string(slurmJobId) + " is no longer known to Slurm"
                      : "Slurm job " + std::to_string(slurmJobId) + " ended " + slurmState;
  // 1. the worker's own account
  boost::system::error_code ec;
  const json::value workerStatus = json::parse(readSmallFile(dir / kStatusFile), ec);
  if (!ec && workerStatus.is_object()) {
    if (const json::value* code = workerStatus.get_object().if_contains("exit_code")) {
      if (const auto value = integerOf(*code)) {
        status.exited = true;
        status.code = static_cast<int>(*value);
        return status;
      }
    }
  }
  // 2. the batch script's (the worker crashed or was killed)
  const std::string exitText = readSmallFile(dir / kExitCodeFile);
  if (!exitText.empty()) {
    char* end = nullptr;
    const long code = std::strtol(exitText.c_str(), &end, 10);
    if (end != exitText.c_str()) {
      if (code > kShellSignalBase && code <= kShellSignalBase + 64) {
        status.signal = static_cast<int>(code - kShellSignalBase);
      } else {
        status.exited = true;
        status.code = static_cast<int>(code);
      }
      return status;
    }
  }
  // 3. nothing in the directory: the job was killed with its batch script (scancel, time
  // limit, node failure) or never started; the reason says what Slurm knew
  return status;
}

}  // namespace

// ---- parsing and validation -----------------------------------------------------------------

std::vector<SlurmJobInfo> parseSqueueJson(const std::string& text) {
  boost::system::error_code ec;
  const json::value root = json::parse(text, ec);
  if (ec || !root.is_object()) throw std::runtime_error("squeue --json printed no JSON object");
  const json::value* jobs = root.get_object().if_contains("jobs");
  if (jobs == nullptr || !jobs->is_array()) {
    throw std::runtime_error("squeue --json printed no \"jobs\" array");
  }
  std::vector<SlurmJobInfo> out;
  for (const json::value& entry : jobs->get_array()) {
    if (!entry.is_object()) continue;
    const json::object& o = entry.get_object();
    SlurmJobInfo info;
    const json::value* id = o.if_contains("job_id");
    if (id == nullptr) continue;
    const auto jobId = integerOf(*id);
    if (!jobId) continue;
    info.jobId = *jobId;
    info.name = stringField(o, "name");
    info.comment = stringField(o, "comment");
    if (const json::value* state = o.if_contains("job_state")) {
      if (state->is_string()) {
        info.state = std::string(state->get_string());
      } else if (state->is_array() && !state->get_array().empty() &&
                 state->get_array()[0].is_string()) {
        info.state = std::string(state->get_array()[0].get_string());  // 23.02+: a list of flags
      }
    }
    if (const json::value* code = o.if_contains("exit_code")) {
      if (code->is_object() && code->get_object().contains("return_code")) {
        if (const auto v = integerOf(code->get_object().at("return_code"))) {
          info.exitCode = static_cast<int>(*v);
        }
      } else if (const auto v = integerOf(*code)) {
        info.exitCode = static_cast<int>(*v);
      }
    }
    out.push_back(std::move(info));
  }
  return out;
}

bool isTerminalSlurmState(const std::string& state) {
  static const char* const kTerminal[] = {"COMPLETED", "FAILED",        "CANCELLED",   "TIMEOUT",
                                          "NODE_FAIL", "OUT_OF_MEMORY", "BOOT_FAIL",   "DEADLINE",
                                          "PREEMPTED", "REVOKED",       "SPECIAL_EXIT"};
  for (const char* s : kTerminal) {
    if (state == s) return true;
  }
  return false;
}

bool isValidSlurmTimeLimit(const std::string& text) {
  static const std::regex kPattern(
      R"(^(\d{1,7}|\d{1,7}:\d{1,2}|\d{1,7}:\d{1,2}:\d{1,2}|\d{1,4}-\d{1,2}|\d{1,4}-\d{1,2}:\d{1,2})"
      R"(|\d{1,4}-\d{1,2}:\d{1,2}:\d{1,2}|infinite|unlimited|INFINITE|UNLIMITED)$)");
  return text.size() <= 32 && std::regex_match(text, kPattern);
}

bool isValidSlurmPartition(const std::string& text) {
  static const std::regex kPattern(R"(^[A-Za-z0-9_.\-]+(,[A-Za-z0-9_.\-]+)*$)");
  return text.size() <= 256 && std::regex_match(text, kPattern);
}

std::string slurmBatchScript(const LaunchSpec& spec) {
  const fs::path dir = spec.jobDirectory;
  std::string script =
      "#!/bin/sh\n"
      "# granular job " +
      spec.jobId +
      ", written by granulard's Slurm executor.\n"
      "# The shell outlives SIGTERM (time limit, scancel) so that it records the worker's exit\n"
      "# code; the worker itself checkpoints on SIGTERM.\n"
      "trap 'true' TERM INT\n"
      "cd " +
      shellQuote(dir.string()) + " || exit 1\n";
  for (const std::string& entry : spec.environment) {
    const auto eq = entry.find('=');
    if (eq == std::string::npos || eq == 0) continue;
    script += "export " + entry.substr(0, eq) + "=" + shellQuote(entry.substr(eq + 1)) + "\n";
  }
  script += "flock -n -E " + std::to_string(kExitLockHeld) + " " +
            shellQuote(spec.lockFile.string()) + " " + shellQuote(spec.program.string());
  for (const std::string& a : spec.arguments) script += " " + shellQuote(a);
  script += "\ncode=$?\n";
  const std::string exitFile = (dir / kExitCodeFile).string();
  script += "echo \"$code\" > " + shellQuote(exitFile + ".tmp") + " && mv -f " +
            shellQuote(exitFile + ".tmp") + " " + shellQuote(exitFile) + "\n";
  script += "exit \"$code\"\n";
  return script;
}

// ---- tracking -------------------------------------------------------------------------------

struct SlurmExecutor::Tracked {
  std::int64_t slurmJobId = 0;
  std::string jobId;
  fs::path dir;
  Clock::time_point knownSince;  ///< a listing begun after this that lacks the job: forgotten
  std::mutex mutex;
  std::condition_variable changed;
  bool done = false;
  ExitStatus status;

  void finish(const ExitStatus& end) {
    {
      std::lock_guard lock(mutex);
      if (done) return;
      done = true;
      status = end;
    }
    changed.notify_all();
  }
};

/// Follows one Slurm job: tails its stdout file, waits for the poller's verdict.
class SlurmExecution : public Execution {
 public:
  SlurmExecution(SlurmExecutor& executor, std::shared_ptr<SlurmExecutor::Tracked> tracked)
      : m_executor(executor), m_tracked(std::move(tracked)) {}
  ~SlurmExecution() override {
    std::lock_guard lock(m_executor.m_mutex);
    const auto it = m_executor.m_tracked.find(m_tracked->slurmJobId);
    if (it != m_executor.m_tracked.end() && it->second == m_tracked) {
      m_executor.m_tracked.erase(it);
    }
  }

  std::int64_t pid() const override { return 0; }
  std::optional<std::int64_t> slurmJobId() const override { return m_tracked->slurmJobId; }

  bool readLine(std::string& line) override {
    for (;;) {
      if (popLine(line)) return true;
      bool done = false;
      bool detached = false;
      {
        std::lock_guard lock(m_tracked->mutex);
        done = m_tracked->done;
        detached = m_tracked->status.detached;
      }
      if (detached) return false;
      readMore();
      if (popLine(line)) return true;
      if (done) {
        if (m_buffer.empty()) return false;
        line = std::move(m_buffer);
        m_buffer.clear();
        return true;
      }
      std::unique_lock lock(m_tracked->mutex);
      m_tracked->changed.wait_for(lock, kTailInterval, [&] { return m_tracked->done; });
    }
  }

  ExitStatus wait() override {
    std::unique_lock lock(m_tracked->mutex);
    m_tracked->changed.wait(lock, [&] { return m_tracked->done; });
    return m_tracked->status;
  }

  void cancel() override {
    m_executor.cancelJob(m_tracked->slurmJobId);
    ExitStatus end;
    end.reason = "Slurm job " + std::to_string(m_tracked->slurmJobId) + " cancelled (scancel)";
    m_tracked->finish(end);
  }

  void release() override {
    ExitStatus end;
    end.detached = true;
    m_tracked->finish(end);
  }

  void abandon() override {}

 private:
  bool popLine(std::string& line) {
    const auto newline = m_buffer.find('\n');
    if (newline == std::string::npos) return false;
    line.assign(m_buffer, 0, newline);
    m_buffer.erase(0, newline + 1);
    return true;
  }

  void readMore() {
    std::ifstream in(m_tracked->dir / kOutputFile, std::ios::binary);
    if (!in) return;
    in.seekg(static_cast<std::streamoff>(m_offset));
    char chunk[kReadChunk];
    while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
      const auto got = static_cast<std::size_t>(in.gcount());
      m_buffer.append(chunk, got);
      m_offset += got;
    }
  }

  SlurmExecutor& m_executor;
  std::shared_ptr<SlurmExecutor::Tracked> m_tracked;
  std::string m_buffer;
  std::size_t m_offset = 0;
};

// ---- the executor ---------------------------------------------------------------------------

SlurmExecutor::SlurmExecutor(SlurmSettings settings) : m_settings(std::move(settings)) {}

SlurmExecutor::~SlurmExecutor() = default;

std::string SlurmExecutor::comment(const std::string& jobId) const {
  return "granular:" + m_settings.tag + ":" + jobId;
}

std::int64_t SlurmExecutor::squeueCalls() const {
  std::lock_guard lock(m_mutex);
  return m_squeueCalls;
}

std::vector<std::string> SlurmExecutor::commandEnvironment() const {
  std::vector<std::string> env;
  if (!m_settings.slurmConf.empty()) env.push_back("SLURM_CONF=" + m_settings.slurmConf.string());
  return env;
}

void SlurmExecutor::cancelJob(std::int64_t slurmJobId) {
  const CommandResult r = runCommand({m_settings.scancel, std::to_string(slurmJobId)},
                                     commandEnvironment(), m_settings.commandTimeoutSeconds);
  if (!r.ok()) logLine("scancel " + std::to_string(slurmJobId) + ": " + r.describe());
}

std::unique_ptr<Execution> SlurmExecutor::follow(const LaunchSpec& spec, std::int64_t slurmJobId,
                                                 Clock::time_point knownSince) {
  auto tracked = std::make_shared<Tracked>();
  tracked->slurmJobId = slurmJobId;
  tracked->jobId = spec.jobId;
  tracked->dir = spec.jobDirectory;
  tracked->knownSince = knownSince;
  {
    std::lock_guard lock(m_mutex);
    m_tracked[slurmJobId] = tracked;
  }
  return std::make_unique<SlurmExecution>(*this, tracked);
}

std::unique_ptr<Execution> SlurmExecutor::start(const LaunchSpec& spec, std::error_code& error,
                                                std::string& message) {
  const fs::path dir = spec.jobDirectory;
  const fs::path script = dir / kScriptFile;
  try {
    fs::create_directories(dir);
    // what the previous run of this job left: the new run writes its own
    for (const char* name : {kOutputFile, kStatusFile, kExitCodeFile}) {
      std::error_code ignored;
      fs::remove(dir / name, ignored);
    }
    schema::writeFileAtomically(script, slurmBatchScript(spec), 0755);
    fs::permissions(script, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                fs::perms::others_read | fs::perms::others_exec);
  } catch (const std::exception& e) {
    error = std::make_error_code(std::errc::io_error);
    message = e.what();
    return nullptr;
  }
  std::vector<std::string> argv = {
      m_settings.sbatch,
      "--parsable",
      "--job-name=granular-" + spec.jobId,
      "--comment=" + comment(spec.jobId),
      "--output=" + (dir / kOutputFile).string(),
      "--error=" + spec.logFile.string(),
      "--open-mode=append",
      "--chdir=" + dir.string(),
      "--nodes=1",
      "--ntasks=1",
      "--cpus-per-task=" + std::to_string(std::max(1, spec.resources.cpus)),
      "--kill-on-invalid-dep=yes"};
  if (!spec.resources.partition.empty()) argv.push_back("--partition=" + spec.resources.partition);
  if (!spec.resources.timeLimit.empty()) argv.push_back("--time=" + spec.resources.timeLimit);
  argv.insert(argv.end(), m_settings.extraSbatchArguments.begin(),
              m_settings.extraSbatchArguments.end());
  argv.push_back(script.string());
  const CommandResult r = runCommand(argv, commandEnvironment(), m_settings.commandTimeoutSeconds);
  if (!r.ok()) {
    error = r.startError ? r.startError : std::make_error_code(std::errc::io_error);
    message = "sbatch " + r.describe();
    return nullptr;
  }
  // --parsable prints "ID" or "ID;CLUSTER"
  char* end = nullptr;
  const long long slurmJobId = std::strtoll(r.out.c_str(), &end, 10);
  if (end == r.out.c_str() || slurmJobId <= 0) {
    error = std::make_error_code(std::errc::protocol_error);
    message = "sbatch printed no job id: " + r.out.substr(0, 200);
    return nullptr;
  }
  logLine("job " + spec.jobId + " submitted as Slurm job " + std::to_string(slurmJobId));
  return follow(spec, slurmJobId, Clock::now());
}

bool SlurmExecutor::refreshListing(Clock::time_point& startedAt) {
  startedAt = Clock::now();
  const CommandResult r = runCommand({m_settings.squeue, "--json"}, commandEnvironment(),
                                     m_settings.commandTimeoutSeconds);
  {
    std::lock_guard lock(m_mutex);
    ++m_squeueCalls;
  }
  if (!r.ok()) {
    logLine("squeue --json: " + r.describe());
    return false;
  }
  try {
    auto listing = parseSqueueJson(r.out);
    std::lock_guard lock(m_mutex);
    m_listing = std::move(listing);
    m_listingAt = startedAt;
  } catch (const std::exception& e) {
    logLine(std::string("squeue --json: ") + e.what());
    return false;
  }
  return true;
}

void SlurmExecutor::poll() {
  std::lock_guard pollLock(m_pollMutex);
  std::vector<std::shared_ptr<Tracked>> tracked;
  {
    std::lock_guard lock(m_mutex);
    for (const auto& [id, t] : m_tracked) tracked.push_back(t);
  }
  if (tracked.empty()) return;  // nothing to follow: no squeue call
  Clock::time_point startedAt;
  if (!refreshListing(startedAt)) return;  // no verdict from a failed call
  std::map<std::int64_t, SlurmJobInfo> byId;
  {
    std::lock_guard lock(m_mutex);
    for (const SlurmJobInfo& info : m_listing) byId[info.jobId] = info;
  }
  for (const auto& t : tracked) {
    {
      std::lock_guard lock(t->mutex);
      if (t->done) continue;
    }
    const auto it = byId.find(t->slurmJobId);
    if (it != byId.end()) {
      if (isTerminalSlurmState(it->second.state)) {
        t->finish(resolveEnd(t->dir, t->slurmJobId, it->second.state));
      }
    } else if (t->knownSince < startedAt) {
      t->finish(resolveEnd(t->dir, t->slurmJobId, ""));
    }
  }
}

std::unique_ptr<Execution> SlurmExecutor::adopt(const LaunchSpec& spec, const AdoptHint& hint) {
  std::optional<std::int64_t> live;
  {
    std::lock_guard pollLock(m_pollMutex);
    bool fresh = false;
    {
      std::lock_guard lock(m_mutex);
      fresh = m_listingAt && Clock::now() - *m_listingAt < kListingReuse;
    }
    Clock::time_point startedAt;
    if (fresh || refreshListing(startedAt)) {
      // a live job with this daemon's tag wins over the recorded id: the daemon may have died
      // between a new sbatch and recording its id
      const std::string tag = comment(spec.jobId);
      std::lock_guard lock(m_mutex);
      for (const SlurmJobInfo& info : m_listing) {
        if (info.comment == tag && !isTerminalSlurmState(info.state) &&
            (!live || info.jobId > *live)) {
          live = info.jobId;
        }
      }
    }
  }
  const std::optional<std::int64_t> slurmJobId = live ? live : hint.slurmJobId;
  if (!slurmJobId) return nullptr;
  logLine("job " + spec.jobId + ": adopted Slurm job " + std::to_string(*slurmJobId));
  // the next poll decides: still listed and alive, ended, or forgotten (then the job directory)
  return follow(spec, *slurmJobId, Clock::now());
}

}  // namespace granular::server
