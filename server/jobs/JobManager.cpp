#include "JobManager.hpp"

#include "granular/schema/AtomicFile.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <chrono>
#include <fstream>

#include "ResultIngestor.hpp"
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
    m_store.requeue(job.id, false);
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

void JobManager::schedulerLoop() {
  for (;;) {
    reapFinished();
    std::unique_lock lock(m_mutex);
    if (m_stopping) return;
    std::vector<std::string> withRoom;
    for (const auto& slot : m_slots) {
      std::size_t running = 0;
      for (const auto& [id, active] : m_active) running += active->slot == slot.get() ? 1 : 0;
      if (running < static_cast<std::size_t>(slot->maxConcurrent)) {
        withRoom.push_back(slot->executor->name());
      }
    }
    if (!withRoom.empty()) {
      lock.unlock();
      std::optional<JobRecord> next;
      const ExecutorSlot* slot = nullptr;
      try {
        next = m_store.nextQueued(withRoom, m_defaultExecutor);
        if (next) slot = slotFor(*next);
        if (next && slot == nullptr) {
          m_store.markFailed(next->id,
                             errorJson("executor_unavailable",
                                       "this daemon has no executor " + next->executorRequest),
                             false);
          next.reset();
        }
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
          m_store.requeue(next->id, false);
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
    m_store.requeue(job.id, false);
    return;
  }
  m_store.markRunning(job.id, executor.name(),
                      execution->pid() > 0 ? std::optional(execution->pid()) : std::nullopt,
                      execution->slurmJobId());
  follow(active, job, dir, *execution);
}

void JobManager::prepareAndStartJob(Active& active, const JobRecord& job, const LaunchSpec& launch,
                                    const fs::path& dir) {
  Executor& executor = *active.slot->executor;
  fs::create_directories(dir);
  // a local worker of a previous daemon may still hold the lock; a Slurm job's worker is
  // not ours to kill (the batch script's flock refuses a second worker instead)
  if (!executor.survivesDaemon() && !waitForLock(dir / "lock")) {
    m_store.markFailed(
        job.id, errorJson("worker_stuck", "a previous worker of this job does not exit"), false);
  } else if (fs::exists(dir / "result.json")) {
    ingest(job, dir);  // the worker finished while no daemon was watching
  } else {
    writeAtomically(dir / "spec.json", job.params + "\n");
    writeAtomically(dir / "analysis.json", job.analysis + "\n");
    startWorker(active, job, launch, dir);
  }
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
    if (stopping) {
      m_store.requeue(job.id, false);
    } else if (!active.cancelled) {
      const std::string what = message.empty() ? ec.message() : message;
      logLine("job " + job.id + ": could not start on " + executor.name() + ": " + what);
      m_store.markFailed(
          job.id,
          errorJson("worker_start_failed", "could not start " + m_config.worker.string() + " on " +
                                               executor.name() + ": " + what),
          false);
    }
    return;
  }
  m_metrics.workerStarted();
  bool cancelledMeanwhile = false;
  {
    std::lock_guard lock(m_mutex);
    cancelledMeanwhile = active.cancelled;
  }
  if (!m_store.markRunning(job.id, executor.name(),
                           execution->pid() > 0 ? std::optional(execution->pid()) : std::nullopt,
                           execution->slurmJobId()) ||
      cancelledMeanwhile) {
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
    try {
      m_store.markFailed(job.id, errorJson("internal", e.what()), false);
    } catch (const std::exception&) {
    }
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
      m_store.updateProgress(job.id, progress);
      lastWrite = Clock::now();
    }
  }
  if (progress.stepsMax > 0) m_store.updateProgress(job.id, progress);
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
  if (cancelled) {
    m_store.markCancelled(job.id);
    std::error_code ignored;
    fs::remove(dir / "checkpoint.bin", ignored);
    return;
  }
  if (status.exited && (status.code == 0 || status.code == 1)) {
    if (fs::exists(dir / "result.json")) {
      ingest(job, dir);
    } else if (status.code == 0) {
      handleCrash(job, "exited 0 without writing result.json", dir);
    } else {
      m_store.markFailed(
          job.id, errorJson("run_failed", fileTail(dir / "worker.log", kErrorTailBytes)), false);
    }
    return;
  }
  if (status.exited && status.code == 2) {
    m_store.markFailed(job.id, errorJson("bad_spec", fileTail(dir / "worker.log", kErrorTailBytes)),
                       false);
    return;
  }
  if (stopping) {
    m_store.requeue(job.id, false);  // checkpointed on SIGTERM: resumes at the next start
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
  const auto current = m_store.job(job.id);
  const int attempts = (current ? current->attempts : job.attempts) + 1;
  if (attempts >= m_config.maxAttempts) {
    const std::string message = "the worker " + reason + " on attempt " + std::to_string(attempts) +
                                " of " + std::to_string(m_config.maxAttempts) + "; giving up";
    logLine("job " + job.id + ": " + message);
    m_store.markFailed(job.id,
                       errorJson("worker_crashed", message,
                                 {{"attempts", attempts},
                                  {"stderr_tail", fileTail(dir / "worker.log", kErrorTailBytes)}}),
                       true);
  } else {
    logLine("job " + job.id + ": the worker " + reason + "; retrying (attempt " +
            std::to_string(attempts + 1) + " of " + std::to_string(m_config.maxAttempts) + ")");
    m_store.requeue(job.id, true);
    wake();
  }
}

void JobManager::ingest(const JobRecord& job, const fs::path& dir) {
  const IngestOutcome outcome = ingestJobDirectory(m_store, job.id, dir);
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
    m_store.markFailed(job.id, errorJson("ingest_failed", outcome.error), false);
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
      running->cancelled = true;
      m_store.markCancelled(jobId);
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
