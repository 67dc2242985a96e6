#include "JobManager.hpp"

#include "granular/schema/AtomicFile.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <boost/json.hpp>
#include <cerrno>
#include <chrono>
#include <fstream>

#include "ResultIngestor.hpp"
#include "common/DiskSpace.hpp"
#include "common/Log.hpp"
#include "granular/schema/JobSpecJson.hpp"

namespace granular::server {

namespace fs = std::filesystem;
namespace json = boost::json;
using schema::JobProgress;
using schema::JobRecord;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::size_t kErrorTailBytes = 2000;
constexpr auto kLockPoll = std::chrono::milliseconds(50);
constexpr auto kSchedulerTick = std::chrono::seconds(1);
constexpr int kExitInterrupted = 3;  ///< the worker checkpointed on SIGTERM/SIGINT
constexpr int kExitDiskFull = 4;     ///< the worker stopped: no space left on device
constexpr auto kRetryFirstDelay = std::chrono::milliseconds(50);
constexpr auto kRetryMaxDelay = std::chrono::seconds(2);
/// A job end the reaper still cannot record is logged again after this long.
constexpr auto kUnrecordedLogEvery = std::chrono::seconds(30);
/// attempt-N/ directories kept in a job directory (the oldest go first).
constexpr int kKeptAttempts = 5;
constexpr const char* kSpareFile = "spare-space";
/// Files of one attempt, moved into attempt-N/ before the next one starts.
constexpr const char* kAttemptFiles[] = {"result.json", "worker.log", "status.json", "worker.out"};
/// The tables an attempt leaves (the worker's CSVs, its --lammps files), removed before the next.
constexpr const char* kTableFiles[] = {"particles.csv", "contacts.csv", "packing.data",
                                       "particles.dump", "contacts.dump"};

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

/// Writes `text` to `path` atomically (temporary file, then rename).
void writeAtomically(const fs::path& path, const std::string& text) {
  schema::writeFileAtomically(path, text);
}

std::string errorJson(const std::string& code, const std::string& message,
                      const json::object& extra = {}) {
  json::object error{{"code", code}, {"message", message}};
  for (const auto& [k, v] : extra) error[k] = v;
  return json::serialize(error);
}

std::optional<double> optionalNumber(const json::object& o, const char* key) {
  const json::value* v = o.if_contains(key);
  if (v == nullptr || !v->is_number()) return std::nullopt;
  return v->to_number<double>();
}

/// The error object of a job that failed on `e`: disk_full when the disk was full, else `code`.
std::string errorFor(const std::exception& e, const std::string& code) {
  if (isDiskFull(e)) return errorJson("disk_full", schema::noSpaceMessage(e.what()));
  return errorJson(code, e.what());
}

/// The last non-empty line of `text`.
std::string lastLine(const std::string& text) {
  std::size_t end = text.find_last_not_of("\n ");
  if (end == std::string::npos) return {};
  const std::size_t begin = text.rfind('\n', end);
  return text.substr(begin == std::string::npos ? 0 : begin + 1,
                     end - (begin == std::string::npos ? 0 : begin + 1) + 1);
}

/// A speed-accuracy study's probe job (params {"probe": ...}) runs `granular-worker probe`.
bool isProbeJob(const JobRecord& job) {
  boost::system::error_code ec;
  const json::value params = json::parse(job.params, ec);
  return !ec && params.is_object() && params.get_object().contains("probe");
}

}  // namespace

std::string fileTail(const fs::path& path, std::size_t maxBytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  const std::size_t start = size > maxBytes ? size - maxBytes : 0;
  in.seekg(static_cast<std::streamoff>(start));
  std::string text(size - start, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

JobManager::JobManager(schema::Store& store, Executor& executor, Metrics& metrics,
                       JobManagerConfig config)
    : m_store(store), m_metrics(metrics), m_config(std::move(config)) {
  auto slot = std::make_unique<ExecutorSlot>();
  slot->executor = &executor;
  slot->jobRoot = m_config.dataDir / "jobs";
  slot->maxConcurrent = m_config.maxConcurrent;
  m_slots.push_back(std::move(slot));
  m_defaultExecutor = m_config.defaultExecutor.empty() ? executor.name() : m_config.defaultExecutor;
}

JobManager::~JobManager() { shutdown(); }

void JobManager::addExecutor(const ExecutorSlot& slot) {
  m_slots.push_back(std::make_unique<ExecutorSlot>(slot));
}

const ExecutorSlot* JobManager::slotFor(const JobRecord& job) const {
  std::string kind = m_defaultExecutor;
  if (!job.executorRequest.empty()) {
    boost::system::error_code ec;
    const json::value request = json::parse(job.executorRequest, ec);
    if (!ec && request.is_object()) {
      if (const json::value* k = request.get_object().if_contains("kind"); k && k->is_string()) {
        kind = std::string(k->get_string());
      }
    }
  }
  for (const auto& slot : m_slots) {
    if (slot->executor->name() == kind) return slot.get();
  }
  return nullptr;
}

LaunchSpec JobManager::launchSpec(const JobRecord& job, const ExecutorSlot& slot) const {
  const fs::path dir = slot.jobRoot / job.id;
  LaunchSpec launch;
  launch.jobId = job.id;
  launch.jobDirectory = dir;
  launch.program = m_config.worker;
  launch.arguments = {"run",
                      (dir / "spec.json").string(),
                      "--out",
                      dir.string(),
                      "--checkpoint-every",
                      schema::formatNumber(m_config.checkpointEverySeconds)};
  if (isProbeJob(job))
    launch.arguments = {"probe", (dir / "spec.json").string(), "--out", dir.string()};
  if (job.analysis != "{}") {
    launch.arguments.push_back("--analysis");
    launch.arguments.push_back((dir / "analysis.json").string());
  }
  launch.logFile = dir / "worker.log";
  launch.lockFile = dir / "lock";
  // resources: the slot's defaults, then the study's executor block; cpus default to threads
  launch.resources = slot.defaults;
  boost::system::error_code ec;
  const json::value params = json::parse(job.params, ec);
  if (!ec && params.is_object()) {
    if (const auto threads = optionalNumber(params.get_object(), "threads")) {
      if (launch.resources.cpus <= 0) launch.resources.cpus = static_cast<int>(*threads);
    }
  }
  if (!job.executorRequest.empty()) {
    const json::value request = json::parse(job.executorRequest, ec);
    if (!ec && request.is_object()) {
      const json::object& o = request.get_object();
      if (const json::value* v = o.if_contains("partition"); v && v->is_string()) {
        launch.resources.partition = std::string(v->get_string());
      }
      if (const json::value* v = o.if_contains("time_limit"); v && v->is_string()) {
        launch.resources.timeLimit = std::string(v->get_string());
      }
      if (const auto cpus = optionalNumber(o, "cpus_per_job")) {
        launch.resources.cpus = static_cast<int>(*cpus);
      }
    }
  }
  launch.resources.cpus = std::max(1, launch.resources.cpus);
  return launch;
}

void JobManager::start() {
  ensureSpare();
  for (const JobRecord& job : m_store.runningJobs()) {
    const ExecutorSlot* slot = nullptr;
    for (const auto& s : m_slots) {
      if (s->executor->name() == job.executor && s->executor->survivesDaemon()) slot = s.get();
    }
    if (slot != nullptr) {
      // a Slurm job goes on without the daemon: follow it again instead of starting it anew
      auto active = std::make_shared<Active>();
      active->jobId = job.id;
      active->slot = slot;
      active->adopt = true;
      std::lock_guard lock(m_mutex);
      m_active[job.id] = active;
      active->thread = std::thread(&JobManager::runJob, this, active, job);
      continue;
    }
    logLine("job " + job.id +
            " was running when the daemon stopped; it resumes from its checkpoint");
    {
      std::lock_guard lock(m_mutex);
      m_recovered.insert(job.id);
    }
    const std::string id = job.id;
    record(id, "requeue it", [this, id] { m_store.requeue(id, false); });
  }
  m_scheduler = std::thread(&JobManager::schedulerLoop, this);
  m_poller = std::thread(&JobManager::pollLoop, this);
}

void JobManager::pollLoop() {
  auto next = Clock::now();
  for (;;) {
    double interval = 0.0;
    for (const auto& slot : m_slots) {
      const double i = slot->executor->pollIntervalSeconds();
      if (i > 0 && (interval == 0.0 || i < interval)) interval = i;
    }
    if (interval == 0.0) return;  // no executor wants polling
    {
      std::unique_lock lock(m_mutex);
      if (m_changed.wait_until(lock, next, [&] { return m_stopping; })) return;
    }
    for (const auto& slot : m_slots) {
      if (slot->executor->pollIntervalSeconds() <= 0) continue;
      try {
        slot->executor->poll();
      } catch (const std::exception& e) {
        logLine(slot->executor->name() + " poll: " + e.what());
      }
    }
    next = Clock::now() +
           std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval));
  }
}

void JobManager::wake() {
  {
    std::lock_guard lock(m_mutex);
    m_wake = true;
  }
  m_changed.notify_all();
}

std::size_t JobManager::runningCount() const {
  std::lock_guard lock(m_mutex);
  std::size_t n = 0;
  for (const auto& [id, active] : m_active) n += active->finished ? 0 : 1;
  return n;
}

void JobManager::reapFinished() {
  std::vector<std::shared_ptr<Active>> done;
  {
    std::lock_guard lock(m_mutex);
    for (auto it = m_active.begin(); it != m_active.end();) {
      if (it->second->finished) {
        done.push_back(it->second);
        it = m_active.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& active : done) {
    if (active->thread.joinable()) active->thread.join();
  }
}

std::string JobManager::queueHeldReason() const {
  std::lock_guard lock(m_mutex);
  return m_heldReason;
}

std::vector<std::string> JobManager::slotsWithSpace(const std::vector<const ExecutorSlot*>& slots) {
  std::vector<std::string> names;
  std::string held;
  for (const ExecutorSlot* slot : slots) {
    const auto free = m_config.minFreeBytes > 0 ? freeBytes(slot->jobRoot) : std::nullopt;
    if (free && *free < m_config.minFreeBytes) {
      held = "waiting for free space: " + formatBytes(*free) + " free in " +
             slot->jobRoot.string() + ", below the reserve of " +
             formatBytes(m_config.minFreeBytes) + " (--min-free-space)";
      continue;
    }
    names.push_back(slot->executor->name());
  }
  const std::string reason = names.empty() ? held : std::string();
  std::string before;
  {
    std::lock_guard lock(m_mutex);
    before = m_heldReason;
    m_heldReason = reason;
  }
  if (!reason.empty() && before.empty()) logLine("no new job starts: " + reason);
  if (reason.empty() && !before.empty()) logLine("free space is back above the reserve");
  return names;
}

void JobManager::schedulerLoop() {
  auto nextReap = Clock::now();
  for (;;) {
    reapFinished();
    if (m_config.reapEverySeconds > 0 && Clock::now() >= nextReap) {
      reap();
      nextReap = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(m_config.reapEverySeconds));
    }
    std::unique_lock lock(m_mutex);
    if (m_stopping) return;
    std::vector<const ExecutorSlot*> withRoom;
    for (const auto& slot : m_slots) {
      std::size_t running = 0;
      for (const auto& [id, active] : m_active) running += active->slot == slot.get() ? 1 : 0;
      if (running < static_cast<std::size_t>(slot->maxConcurrent)) withRoom.push_back(slot.get());
    }
    if (!withRoom.empty()) {
      lock.unlock();
      const std::vector<std::string> names = slotsWithSpace(withRoom);
      std::optional<JobRecord> next;
      const ExecutorSlot* slot = nullptr;
      try {
        if (!names.empty()) next = m_store.nextQueued(names, m_defaultExecutor);
        if (next) slot = slotFor(*next);
        if (next && slot == nullptr) {
          m_store.markFailed(next->id,
                             errorJson("executor_unavailable",
                                       "this daemon has no executor " + next->executorRequest),
                             false);
          next.reset();
        }
        // a failed write leaves the job queued: the next tick tries again
        if (next && !m_store.markRunning(next->id, slot->executor->name(), std::nullopt)) {
          next.reset();
        }
      } catch (const std::exception& e) {
        logLine(std::string("scheduler: ") + e.what());
        next.reset();
      }
      lock.lock();
      if (next) {
        if (m_stopping) {
          lock.unlock();
          const std::string id = next->id;
          tryWrite(id, "requeue it", [this, id] { m_store.requeue(id, false); });
          return;
        }
        if (const auto it = m_active.find(next->id); it != m_active.end()) {
          // a retry of a job whose previous runner is still returning: join that one first
          const auto previous = it->second;
          m_active.erase(it);
          lock.unlock();
          if (previous->thread.joinable()) previous->thread.join();
          lock.lock();
        }
        auto active = std::make_shared<Active>();
        active->jobId = next->id;
        active->slot = slot;
        m_active[next->id] = active;
        active->thread = std::thread(&JobManager::runJob, this, active, *next);
        continue;
      }
    }
    m_changed.wait_for(lock, kSchedulerTick, [&] { return m_stopping || m_wake; });
    m_wake = false;
  }
}

bool JobManager::durably(const std::string& jobId, const std::string& what,
                         const std::function<void()>& write) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(m_config.storeRetrySeconds));
  Clock::duration delay = kRetryFirstDelay;
  for (int attempt = 1;; ++attempt) {
    try {
      write();
      if (attempt > 1) {
        logLine("job " + jobId + ": could " + what + " on try " + std::to_string(attempt));
      }
      return true;
    } catch (const std::exception& e) {
      const bool full = isDiskFull(e);
      logLine("job " + jobId + ": could not " + what + " (try " + std::to_string(attempt) +
              "): " + e.what() + (full ? " (disk full)" : ""));
      if (full && releaseSpare()) continue;
      if (Clock::now() + delay > deadline) return false;
      std::unique_lock lock(m_mutex);
      if (m_changed.wait_for(lock, delay, [&] { return m_stopping; })) return false;
      delay = std::min<Clock::duration>(delay * 2, kRetryMaxDelay);
    }
  }
}

void JobManager::record(const std::string& jobId, const std::string& what,
                        std::function<void()> write) {
  if (durably(jobId, what, write)) return;
  logLine("job " + jobId + ": left to the reaper, which tries to " + what + " again every " +
          schema::formatNumber(m_config.reapEverySeconds) + " s");
  std::lock_guard lock(m_mutex);
  m_unrecorded[jobId] = Unrecorded{what, std::move(write), Clock::now()};
}

bool JobManager::tryWrite(const std::string& jobId, const std::string& what,
                          const std::function<void()>& write) {
  try {
    write();
    return true;
  } catch (const std::exception& e) {
    logLine("job " + jobId + ": could not " + what + ": " + e.what());
    return false;
  }
}

void JobManager::reap() {
  ensureSpare();
  // a dead local worker whose children hold its output open: the runner waits on them
  {
    std::lock_guard lock(m_mutex);
    for (const auto& [id, active] : m_active) {
      if (!active->finished && active->execution && active->execution->killOrphans()) {
        logLine("job " + id + ": its worker " + std::to_string(active->execution->pid()) +
                " is dead; killed the processes it left holding its output");
      }
    }
  }
  std::vector<JobRecord> running;
  try {
    running = m_store.runningJobs();
  } catch (const std::exception& e) {
    logLine(std::string("reaper: cannot list the running jobs: ") + e.what());
    return;
  }
  std::set<std::string> runningIds;
  for (const JobRecord& job : running) {
    runningIds.insert(job.id);
    std::optional<Unrecorded> unrecorded;
    {
      std::lock_guard lock(m_mutex);
      const auto it = m_active.find(job.id);
      if (it != m_active.end() && !it->second->finished) continue;  // its runner follows it
      if (const auto u = m_unrecorded.find(job.id); u != m_unrecorded.end()) unrecorded = u->second;
    }
    if (unrecorded) {
      // the runner knew how the job ended but the store refused to record it
      try {
        unrecorded->write();
        logLine("job " + job.id + ": the reaper could " + unrecorded->what);
        std::lock_guard lock(m_mutex);
        m_unrecorded.erase(job.id);
      } catch (const std::exception& e) {
        if (isDiskFull(e)) releaseSpare();
        std::lock_guard lock(m_mutex);
        auto& entry = m_unrecorded[job.id];
        if (Clock::now() - entry.lastLog >= kUnrecordedLogEvery) {
          logLine("job " + job.id + ": the reaper still cannot " + unrecorded->what + ": " +
                  e.what());
          entry.lastLog = Clock::now();
        }
      }
      continue;
    }
    const ExecutorSlot* adopter = nullptr;
    for (const auto& s : m_slots) {
      if (s->executor->name() == job.executor && s->executor->survivesDaemon()) adopter = s.get();
    }
    if (adopter != nullptr) {
      // the executor knows whether the worker is still there: follow it, or requeue the job
      logLine("job " + job.id + " is running on " + job.executor + " without a runner; adopting");
      auto active = std::make_shared<Active>();
      active->jobId = job.id;
      active->slot = adopter;
      active->adopt = true;
      std::lock_guard lock(m_mutex);
      m_active[job.id] = active;
      active->thread = std::thread(&JobManager::runJob, this, active, job);
      continue;
    }
    // a local job without a runner has no worker either (a worker dies with its execution)
    const int attempts = job.attempts + 1;
    const std::string cause = "the job was running without a worker (" +
                              (job.workerPid ? "pid " + std::to_string(*job.workerPid) + " gone"
                                             : std::string("none was recorded")) +
                              ") and its end was never recorded";
    try {
      if (attempts >= m_config.maxAttempts) {
        const std::string message = cause + "; attempt " + std::to_string(attempts) + " of " +
                                    std::to_string(m_config.maxAttempts) + ", giving up";
        logLine("job " + job.id + ": " + message);
        m_store.markFailed(job.id, errorJson("worker_lost", message, {{"attempts", attempts}}),
                           true);
      } else {
        logLine("job " + job.id + ": " + cause + "; requeued (attempt " +
                std::to_string(attempts + 1) + " of " + std::to_string(m_config.maxAttempts) + ")");
        {
          std::lock_guard lock(m_mutex);
          m_recovered.insert(job.id);
        }
        m_store.requeue(job.id, true);
        wake();
      }
    } catch (const std::exception& e) {
      logLine("job " + job.id + ": the reaper cannot end it yet: " + e.what());
      if (isDiskFull(e)) releaseSpare();
    }
  }
  // the job ended otherwise meanwhile (cancelled through the API): nothing left to record
  std::lock_guard lock(m_mutex);
  for (auto it = m_unrecorded.begin(); it != m_unrecorded.end();) {
    it = runningIds.count(it->first) > 0 ? std::next(it) : m_unrecorded.erase(it);
  }
}

void JobManager::ensureSpare() {
  if (m_config.spareBytes == 0) return;
  const fs::path path = m_config.dataDir / kSpareFile;
  std::error_code ec;
  if (fs::exists(path, ec)) return;
  const auto free = freeBytes(m_config.dataDir);
  if (!free || *free < m_config.minFreeBytes + m_config.spareBytes) return;
  try {
    schema::AtomicFile file(path, 0600);
    const std::string zeros(std::size_t{1} << 16, '\0');
    for (std::uint64_t written = 0; written < m_config.spareBytes; written += zeros.size()) {
      file.write(
          std::string_view(zeros).substr(0, static_cast<std::size_t>(std::min<std::uint64_t>(
                                                zeros.size(), m_config.spareBytes - written))));
    }
    file.commit();
    logLine("wrote the spare " + path.string() + " (" + formatBytes(m_config.spareBytes) +
            "), deleted to record job ends when the disk is full");
  } catch (const std::exception& e) {
    logLine("cannot write the spare " + path.string() + ": " + e.what());
  }
}

bool JobManager::releaseSpare() {
  if (m_config.spareBytes == 0) return false;
  const fs::path path = m_config.dataDir / kSpareFile;
  std::error_code ec;
  if (!fs::remove(path, ec)) return false;
  logLine("disk full: deleted the spare " + path.string() + " (" +
          formatBytes(m_config.spareBytes) + ") to record job ends");
  return true;
}

bool JobManager::waitForLock(const fs::path& lockFile) {
  const int fd = ::open(lockFile.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) return false;
  const auto start = Clock::now();
  bool killed = false;
  bool acquired = false;
  while (!(acquired = ::flock(fd, LOCK_EX | LOCK_NB) == 0)) {
    const double waited = seconds(Clock::now() - start);
    if (!killed && waited > m_config.orphanWaitSeconds / 2) {
      // the previous daemon's worker got SIGTERM when it died; it had its chance to checkpoint
      const std::string text = fileTail(lockFile, 32);
      const long pid = std::strtol(text.c_str(), nullptr, 10);
      if (pid > 1) {
        logLine("killing worker " + std::to_string(pid) + " left over from a previous daemon");
        ::kill(static_cast<pid_t>(pid), SIGKILL);
      }
      killed = true;
    }
    if (waited > m_config.orphanWaitSeconds) break;
    std::this_thread::sleep_for(kLockPoll);
  }
  if (acquired) ::flock(fd, LOCK_UN);
  ::close(fd);
  return acquired;
}

void JobManager::adoptJob(Active& active, const JobRecord& job, const LaunchSpec& launch,
                          const fs::path& dir) {
  Executor& executor = *active.slot->executor;
  AdoptHint hint;
  hint.slurmJobId = job.slurmJobId;
  std::unique_ptr<Execution> adopted = executor.adopt(launch, hint);
  Execution* execution = nullptr;
  {
    std::lock_guard lock(m_mutex);
    active.execution = std::move(adopted);
    execution = active.execution.get();
    if (m_stopping && execution != nullptr) execution->release();
  }
  if (execution == nullptr) {
    logLine("job " + job.id + " was running on " + executor.name() +
            " when the daemon stopped and is not there any more; it starts again");
    {
      std::lock_guard lock(m_mutex);
      m_recovered.insert(job.id);
    }
    const std::string id = job.id;
    record(id, "requeue it", [this, id] { m_store.requeue(id, false); });
    return;
  }
  tryWrite(job.id, "record its worker", [&] {
    m_store.markRunning(job.id, executor.name(),
                        execution->pid() > 0 ? std::optional(execution->pid()) : std::nullopt,
                        execution->slurmJobId());
  });
  follow(active, job, dir, *execution);
}

void JobManager::prepareAndStartJob(Active& active, const JobRecord& job, const LaunchSpec& launch,
                                    const fs::path& dir) {
  Executor& executor = *active.slot->executor;
  fs::create_directories(dir);
  bool recovered = false;
  {
    std::lock_guard lock(m_mutex);
    recovered = m_recovered.erase(job.id) > 0;
  }
  // a local worker of a previous daemon may still hold the lock; a Slurm job's worker is
  // not ours to kill (the batch script's flock refuses a second worker instead)
  if (!executor.survivesDaemon() && !waitForLock(dir / "lock")) {
    const std::string id = job.id;
    record(id, "mark it failed", [this, id] {
      m_store.markFailed(
          id, errorJson("worker_stuck", "a previous worker of this job does not exit"), false);
    });
  } else if (recovered && fs::exists(dir / "result.json")) {
    ingest(job, dir);  // the worker finished while no one was watching
  } else {
    // a new attempt (a retry, a resubmission): what an earlier one left is never read as its own
    if (!recovered) setAsidePreviousAttempt(job, dir);
    writeAtomically(dir / "spec.json", job.params + "\n");
    writeAtomically(dir / "analysis.json", job.analysis + "\n");
    startWorker(active, job, launch, dir);
  }
}

void JobManager::setAsidePreviousAttempt(const JobRecord& job, const fs::path& dir) {
  std::error_code ec;
  for (const char* name : kTableFiles) fs::remove(dir / name, ec);
  fs::remove_all(dir / "plots", ec);
  std::vector<const char*> present;
  for (const char* name : kAttemptFiles) {
    if (fs::exists(dir / name, ec)) present.push_back(name);
  }
  if (present.empty()) return;
  // attempt-N/, N one more than the highest there; the oldest beyond kKeptAttempts go
  std::vector<int> numbers;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("attempt-", 0) != 0) continue;
    const std::string digits = name.substr(8);
    if (!digits.empty() && digits.find_first_not_of("0123456789") == std::string::npos &&
        digits.size() < 9) {
      numbers.push_back(std::stoi(digits));
    }
  }
  std::sort(numbers.begin(), numbers.end());
  const int next = numbers.empty() ? 1 : numbers.back() + 1;
  for (std::size_t k = 0; k + kKeptAttempts <= numbers.size(); ++k) {
    fs::remove_all(dir / ("attempt-" + std::to_string(numbers[k])), ec);
  }
  const fs::path aside = dir / ("attempt-" + std::to_string(next));
  const bool made = fs::create_directory(aside, ec);
  for (const char* name : present) {
    if (made && (::rename((dir / name).c_str(), (aside / name).c_str()) == 0 || errno == ENOENT)) {
      continue;
    }
    // no room for the directory: the files go (a stale result must never stay in place)
    if (!fs::remove(dir / name, ec) && fs::exists(dir / name)) {
      throw std::runtime_error("cannot remove the previous attempt's " + (dir / name).string() +
                               ": " + ec.message());
    }
  }
  logLine("job " + job.id + ": the previous attempt's files " +
          (made ? "are in " + aside.string() : std::string("were removed")));
}

void JobManager::startWorker(Active& active, const JobRecord& job, const LaunchSpec& launch,
                             const fs::path& dir) {
  Executor& executor = *active.slot->executor;
  std::error_code ec;
  std::string message;
  Execution* execution = nullptr;
  {
    std::lock_guard lock(m_mutex);
    if (m_stopping || active.cancelled) ec = std::make_error_code(std::errc::operation_canceled);
  }
  if (!ec) {
    // outside the lock: sbatch may take a while
    std::unique_ptr<Execution> started = executor.start(launch, ec, message);
    std::lock_guard lock(m_mutex);
    active.execution = std::move(started);
    execution = active.execution.get();
    // shutdown() released the executions it saw; this one started just after
    if (m_stopping && execution != nullptr) execution->release();
  }
  if (execution == nullptr) {
    bool stopping = false;
    {
      std::lock_guard lock(m_mutex);
      stopping = m_stopping;
    }
    const std::string id = job.id;
    if (stopping) {
      tryWrite(id, "requeue it", [this, id] { m_store.requeue(id, false); });
    } else if (!active.cancelled) {
      const std::string what = message.empty() ? ec.message() : message;
      logLine("job " + job.id + ": could not start on " + executor.name() + ": " + what);
      const bool full = ec == std::errc::no_space_on_device || ec.value() == EDQUOT;
      const std::string error =
          full ? errorJson("disk_full",
                           schema::noSpaceMessage("could not start " + m_config.worker.string() + " in " +
                                          dir.string() + ": " + what))
               : errorJson("worker_start_failed", "could not start " + m_config.worker.string() +
                                                      " on " + executor.name() + ": " + what);
      record(id, "mark it failed", [this, id, error] { m_store.markFailed(id, error, false); });
    }
    return;
  }
  m_metrics.workerStarted();
  bool cancelledMeanwhile = false;
  {
    std::lock_guard lock(m_mutex);
    cancelledMeanwhile = active.cancelled;
  }
  // the pid is for people and the reaper; a failed write of it does not stop the worker
  bool stillWanted = true;
  tryWrite(job.id, "record its worker", [&] {
    stillWanted =
        m_store.markRunning(job.id, executor.name(),
                            execution->pid() > 0 ? std::optional(execution->pid()) : std::nullopt,
                            execution->slurmJobId());
  });
  if (!stillWanted || cancelledMeanwhile) {
    execution->cancel();  // cancelled between scheduling and start
  }
  const auto slurmJobId = execution->slurmJobId();
  logLine(
      "job " + job.id + " started on " + executor.name() +
      (execution->pid() > 0 ? ", worker pid " + std::to_string(execution->pid()) : std::string()) +
      (slurmJobId ? ", Slurm job " + std::to_string(*slurmJobId) : std::string()));
  follow(active, job, dir, *execution);
}

void JobManager::runJob(std::shared_ptr<Active> active, JobRecord job) {
  const ExecutorSlot& slot = *active->slot;
  const fs::path dir = slot.jobRoot / job.id;
  try {
    const LaunchSpec launch = launchSpec(job, slot);
    if (active->adopt) {
      adoptJob(*active, job, launch, dir);
    } else {
      prepareAndStartJob(*active, job, launch, dir);
    }
  } catch (const std::exception& e) {
    logLine("job " + job.id + ": " + e.what());
    const std::string id = job.id;
    const std::string error = errorFor(e, "internal");
    record(id, "mark it failed", [this, id, error] { m_store.markFailed(id, error, false); });
  }
  {
    std::lock_guard lock(m_mutex);
    active->finished = true;
    m_wake = true;
  }
  m_changed.notify_all();
}

void JobManager::follow(Active& active, const JobRecord& job, const fs::path& dir,
                        Execution& execution) {
  std::string line;
  JobProgress progress;
  bool progressFailed = false;
  auto lastWrite = Clock::now() - std::chrono::hours(1);
  while (execution.readLine(line)) {
    boost::system::error_code parseError;
    const json::value event = json::parse(line, parseError);
    if (parseError || !event.is_object()) continue;
    const json::object& o = event.get_object();
    const json::value* kind = o.if_contains("event");
    if (kind == nullptr || !kind->is_string()) continue;
    bool flush = kind->get_string() == "checkpoint";
    if (kind->get_string() == "progress") {
      progress.step = static_cast<std::int64_t>(optionalNumber(o, "step").value_or(0));
      progress.stepsMax = static_cast<std::int64_t>(optionalNumber(o, "steps_max").value_or(0));
      progress.fraction = optionalNumber(o, "fraction").value_or(0.0);
      progress.kineticEnergy = optionalNumber(o, "ke");
      progress.particleStepsPerSecond = optionalNumber(o, "particle_steps_per_s");
      flush = seconds(Clock::now() - lastWrite) >= m_config.progressWriteSeconds;
    }
    if (flush && progress.stepsMax > 0) {
      // progress is advisory: a failed write is logged once and the run goes on
      const bool ok =
          tryWrite(job.id, "store its progress", [&] { m_store.updateProgress(job.id, progress); });
      if (ok && progressFailed) logLine("job " + job.id + ": its progress is stored again");
      progressFailed = !ok;
      lastWrite = ok ? Clock::now() : Clock::now() + std::chrono::seconds(5);
    }
  }
  if (progress.stepsMax > 0) {
    tryWrite(job.id, "store its progress", [&] { m_store.updateProgress(job.id, progress); });
  }
  const ExitStatus status = execution.wait();
  finishRun(active, job, dir, status);
}

void JobManager::finishRun(Active& active, const JobRecord& job, const fs::path& dir,
                           const ExitStatus& status) {
  bool cancelled = false;
  bool stopping = false;
  {
    std::lock_guard lock(m_mutex);
    cancelled = active.cancelled;
    stopping = m_stopping;
  }
  if (status.detached) {
    logLine("job " + job.id + " goes on without the daemon; the next one adopts it");
    return;  // stays running, with its Slurm job id
  }
  logLine("job " + job.id + " worker ended: " + status.describe());
  const std::string id = job.id;
  if (cancelled) {
    record(id, "mark it cancelled", [this, id] { m_store.markCancelled(id); });
    std::error_code ignored;
    fs::remove(dir / "checkpoint.bin", ignored);
    return;
  }
  const bool diskFull = status.exited && status.code == kExitDiskFull;
  if (status.exited && (status.code == 0 || status.code == 1 || diskFull)) {
    if (fs::exists(dir / "result.json")) {
      ingest(job, dir);
    } else if (status.code == 0) {
      handleCrash(job, "exited 0 without writing result.json", dir);
    } else {
      const std::string tail = fileTail(dir / "worker.log", kErrorTailBytes);
      const std::string error =
          diskFull
              ? errorJson("disk_full", schema::noSpaceMessage("the worker stopped in " + dir.string() +
                                                      (tail.empty() ? std::string(" (exit code 4)")
                                                                    : ": " + lastLine(tail))))
              : errorJson("run_failed", tail);
      record(id, "mark it failed", [this, id, error] { m_store.markFailed(id, error, false); });
    }
    return;
  }
  if (status.exited && status.code == 2) {
    const std::string error = errorJson("bad_spec", fileTail(dir / "worker.log", kErrorTailBytes));
    record(id, "mark it failed", [this, id, error] { m_store.markFailed(id, error, false); });
    return;
  }
  if (stopping) {
    // checkpointed on SIGTERM: resumes at the next start (a failed write: the next daemon
    // finds it running and requeues it)
    tryWrite(id, "requeue it", [this, id] { m_store.requeue(id, false); });
    return;
  }
  if (status.exited && status.code == kExitInterrupted) {
    handleCrash(job, "was interrupted (SIGTERM or SIGINT from outside the daemon)", dir);
  } else if (status.exited && status.code == kExitLockHeld) {
    handleCrash(job, "found its job locked by another process", dir);
  } else {
    handleCrash(job, status.describe(), dir);
  }
}

void JobManager::handleCrash(const JobRecord& job, const std::string& reason, const fs::path& dir) {
  m_metrics.workerCrashed();
  std::optional<JobRecord> current;
  tryWrite(job.id, "read its attempts", [&] { current = m_store.job(job.id); });
  const int attempts = (current ? current->attempts : job.attempts) + 1;
  const std::string id = job.id;
  if (attempts >= m_config.maxAttempts) {
    const std::string message = "the worker " + reason + " on attempt " + std::to_string(attempts) +
                                " of " + std::to_string(m_config.maxAttempts) + "; giving up";
    logLine("job " + job.id + ": " + message);
    const std::string error = errorJson(
        "worker_crashed", message,
        {{"attempts", attempts}, {"stderr_tail", fileTail(dir / "worker.log", kErrorTailBytes)}});
    record(id, "mark it failed", [this, id, error] { m_store.markFailed(id, error, true); });
  } else {
    logLine("job " + job.id + ": the worker " + reason + "; retrying (attempt " +
            std::to_string(attempts + 1) + " of " + std::to_string(m_config.maxAttempts) + ")");
    record(id, "requeue it", [this, id] { m_store.requeue(id, true); });
    wake();
  }
}

void JobManager::ingest(const JobRecord& job, const fs::path& dir) {
  record(job.id, "store its result", [this, job, dir] { ingestOnce(job, dir); });
}

void JobManager::ingestOnce(const JobRecord& job, const fs::path& dir) {
  const IngestOutcome outcome = ingestJobDirectory(m_store, job.id, dir);
  if (outcome.storeFailed) {
    // the directory is fine: throw, so that the ingest is tried again
    throw schema::StoreError(0, outcome.error, outcome.diskFull ? ENOSPC : 0);
  }
  if (outcome.ok) {
    m_metrics.jobIngested(outcome.seconds, outcome.contacts);
    logLine("job " + job.id + " succeeded: ingested " + std::to_string(outcome.particles) +
            " particles and " + std::to_string(outcome.contacts) + " contacts in " +
            schema::formatNumber(outcome.seconds) + " s");
    if (!m_config.keepBulkFiles) {
      std::error_code ignored;
      for (const char* name : {"particles.csv", "contacts.csv", "checkpoint.bin"}) {
        fs::remove(dir / name, ignored);
      }
    }
  } else if (outcome.workerFailed) {
    logLine("job " + job.id + " failed: " + outcome.error);
    m_store.markFailed(job.id, outcome.error, false);
  } else if (!outcome.stale) {
    logLine("job " + job.id + ": ingest failed: " + outcome.error);
    m_store.markFailed(job.id,
                       outcome.diskFull ? errorJson("disk_full", schema::noSpaceMessage(outcome.error))
                                        : errorJson("ingest_failed", outcome.error),
                       false);
  }
}

CancelOutcome JobManager::cancel(const std::string& jobId) {
  const auto job = m_store.job(jobId);
  if (!job) return CancelOutcome::NotFound;
  if (schema::isTerminal(job->state)) return CancelOutcome::AlreadyFinished;
  std::shared_ptr<Active> running;
  Execution* execution = nullptr;
  {
    std::lock_guard lock(m_mutex);
    const auto it = m_active.find(jobId);
    if (it != m_active.end() && !it->second->finished) {
      running = it->second;
      m_store.markCancelled(jobId);  // a failed write (disk full) changes nothing: it throws
      running->cancelled = true;
      execution = running->execution.get();
    }
  }
  if (running) {
    // outside the lock (scancel may take a while); `running` keeps the execution alive
    if (execution != nullptr) execution->cancel();
    logLine("job " + jobId + " cancelled");
    return CancelOutcome::Cancelled;
  }
  return m_store.markCancelled(jobId) ? CancelOutcome::Cancelled : CancelOutcome::AlreadyFinished;
}

void JobManager::shutdown() {
  {
    std::lock_guard lock(m_mutex);
    if (m_stopping) return;
    m_stopping = true;
    for (auto& [id, active] : m_active) {
      if (active->execution) active->execution->release();
    }
  }
  m_changed.notify_all();
  if (m_scheduler.joinable()) m_scheduler.join();
  if (m_poller.joinable()) m_poller.join();
  {
    std::unique_lock lock(m_mutex);
    const bool allDone =
        m_changed.wait_for(lock, std::chrono::duration<double>(m_config.shutdownGraceSeconds), [&] {
          for (auto& [id, active] : m_active) {
            if (!active->finished) return false;
          }
          return true;
        });
    if (!allDone) {
      for (auto& [id, active] : m_active) {
        if (!active->finished && active->execution) active->execution->abandon();
      }
    }
  }
  std::map<std::string, std::shared_ptr<Active>> remaining;
  {
    std::lock_guard lock(m_mutex);
    remaining.swap(m_active);
  }
  for (auto& [id, active] : remaining) {
    if (active->thread.joinable()) active->thread.join();
  }
}

}  // namespace granular::server
