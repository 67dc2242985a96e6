/// The job manager against failures: store writes refused (another connection holds the write
/// lock, a real SQLITE_BUSY), a worker that dies while its children hold its output open, a
/// running row without a worker, a stale result in a resubmitted job's directory, a worker out
/// of disk space, a reserve of free space. The worker is a shell script whose behaviour each test
/// writes; the executor, the store and the manager are the real ones. And the disk-space helpers.

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <boost/json.hpp>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "common/DiskSpace.hpp"
#include "executors/Executor.hpp"
#include "granular/schema/AtomicFile.hpp"
#include "granular/schema/JobResultJson.hpp"
#include "granular/schema/JobSpecJson.hpp"
#include "granular/schema/Store.hpp"
#include "jobs/JobManager.hpp"

namespace fs = std::filesystem;
namespace json = boost::json;
using namespace granular;
using namespace granular::server;
using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kJobId = "00000000000000a1";
constexpr int kBusyTimeoutMs = 50;

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void writeText(const fs::path& path, const std::string& text) {
  schema::writeFileAtomically(path, text, 0755);
}

/// A worker result that ingests: a golden result.json (its masked wall-clock numbers filled).
std::string goodResult() {
  std::string text = readText(fs::path(GRANULAR_SOURCE_DIR) / "tests" / "regression" / "golden" /
                              "flat-hertz-frictionless" / "result.json");
  for (const std::string key : {"\"wall_s\":", "\"particle_steps_per_s\":"}) {
    const auto at = text.find(key + "null");
    if (at != std::string::npos) text.replace(at + key.size(), 4, "1.25E3");
  }
  return text;
}

std::string failedResult(const std::string& message) {
  schema::JobResult failed;
  failed.params = schema::jobSpecFromJson(json::parse(R"({"n":100,"box":[6,6]})"));
  failed.error = {"internal_error", message, std::nullopt, std::nullopt};
  return schema::jobResultText(failed);
}

/// A store, a local executor and a manager whose worker is DIR/worker.sh: it runs
/// DIR/behaviour.sh with $out set to the job directory (`worker run SPEC --out DIR ...`).
class Rig {
 public:
  explicit Rig(const std::function<void(JobManagerConfig&)>& tune = {}) {
    std::string pattern = (fs::temp_directory_path() / "granular-jobmanager-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp");
    m_root = pattern;
    writeText(m_root / "worker.sh",
              "#!/bin/sh\nout=\"$4\"\n. \"" + (m_root / "behaviour.sh").string() + "\"\n");
    writeText(m_root / "good-result.json", goodResult());
    behave("exit 0\n");
    store = std::make_unique<schema::Store>((m_root / "db.sqlite").string(), 4, kBusyTimeoutMs);
    JobManagerConfig config;
    config.dataDir = m_root;
    config.worker = m_root / "worker.sh";
    config.maxAttempts = 3;
    config.storeRetrySeconds = 0.3;
    config.reapEverySeconds = 0.2;
    if (tune) tune(config);
    jobs = std::make_unique<JobManager>(*store, executor, metrics, config);
    jobs->start();
  }
  ~Rig() {
    jobs.reset();
    store.reset();
    std::error_code ignored;
    fs::remove_all(m_root, ignored);
  }
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  /// The worker's next starts run `script` (sh).
  void behave(const std::string& script) { writeText(m_root / "behaviour.sh", script); }
  const fs::path& root() const { return m_root; }
  fs::path jobDir() const { return m_root / "jobs" / kJobId; }

  /// Submits the one job of these tests (again: a failed or cancelled one is queued again).
  void submit() {
    schema::StudyRecord study;
    study.id = "00000000000000b1";
    study.name = "durable";
    study.spec = "{}";
    schema::NewJob job;
    job.id = kJobId;
    job.hash = "hash-a1";
    job.params = R"({"n":100,"box":[6,6]})";
    job.analysis = "{}";
    job.engineVersion = "test";
    job.seed = 1;
    job.sweep = "{}";
    store->insertStudy(study, {job});
    jobs->wake();
  }

  schema::JobRecord job() { return *store->job(kJobId); }

  /// Polls the job until `done` holds; false after `seconds`.
  bool waitFor(const std::function<bool(const schema::JobRecord&)>& done, double seconds) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < deadline) {
      if (done(job())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  bool waitForState(schema::JobState state, double seconds) {
    return waitFor([&](const schema::JobRecord& j) { return j.state == state; }, seconds);
  }

  std::unique_ptr<schema::Store> store;
  LocalExecutor executor{0};
  Metrics metrics;
  std::unique_ptr<JobManager> jobs;

 private:
  fs::path m_root;
};

/// A second connection that holds the database's write lock (BEGIN IMMEDIATE) while it lives:
/// every write of the store then fails with SQLITE_BUSY after its busy timeout.
class WriteLock {
 public:
  explicit WriteLock(const fs::path& database) {
    if (sqlite3_open(database.c_str(), &m_db) != SQLITE_OK ||
        sqlite3_exec(m_db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
      throw std::runtime_error("cannot take the write lock of " + database.string());
    }
  }
  ~WriteLock() { release(); }
  WriteLock(const WriteLock&) = delete;
  WriteLock& operator=(const WriteLock&) = delete;
  void release() {
    if (m_db == nullptr) return;
    sqlite3_exec(m_db, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close(m_db);
    m_db = nullptr;
  }

 private:
  sqlite3* m_db = nullptr;
};

std::string errorCode(const schema::JobRecord& job) {
  if (job.error.empty()) return {};
  return std::string(json::parse(job.error).at("code").as_string());
}

}  // namespace

TEST(JobManager, AJobEndTheStoreRefusesIsRetriedAndRecordedByTheReaper) {
  Rig rig;
  // the first attempt waits for the go, then dies; the second succeeds
  rig.behave("while [ ! -e \"" + (rig.root() / "go").string() +
             "\" ]; do sleep 0.02; done\nkill -9 $$\n");
  rig.submit();
  ASSERT_TRUE(rig.waitFor([](const auto& j) { return j.workerPid.has_value(); }, 10));
  {
    WriteLock lock(rig.root() / "db.sqlite");
    writeText(rig.root() / "go", "");
    // the runner's requeue fails for storeRetrySeconds, then the reaper tries every 0.2 s
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    rig.behave("cp \"" + (rig.root() / "good-result.json").string() +
               "\" \"$out/result.json\"\nexit 0\n");
    EXPECT_EQ(rig.job().state, schema::JobState::Running);  // the store could not be written
  }
  const auto released = Clock::now();
  ASSERT_TRUE(rig.waitForState(schema::JobState::Succeeded, 10)) << rig.job().error;
  std::cout << "requeued and succeeded "
            << std::chrono::duration<double>(Clock::now() - released).count()
            << " s after the store took writes again\n";
  EXPECT_EQ(rig.job().attempts, 1);
}

TEST(JobManager, ADeadWorkerWhoseChildHoldsItsOutputIsReaped) {
  Rig rig([](JobManagerConfig& c) { c.maxAttempts = 1; });
  // the child keeps the worker's stdout open for 20 s after the worker is killed
  rig.behave("sleep 20 &\nkill -9 $$\n");
  const auto start = Clock::now();
  rig.submit();
  ASSERT_TRUE(rig.waitForState(schema::JobState::Failed, 5))
      << "still " << schema::jobStateName(rig.job().state);
  std::cout << "failed after " << std::chrono::duration<double>(Clock::now() - start).count()
            << " s\n";
  EXPECT_EQ(errorCode(rig.job()), "worker_crashed") << rig.job().error;
}

TEST(JobManager, AResubmittedJobStartsFromACleanDirectory) {
  Rig rig;
  rig.behave("printf '%s' '" + failedResult("transient: the scratch disk went away") +
             "' > \"$out/result.json\"\necho 'first attempt' >&2\nexit 1\n");
  rig.submit();
  ASSERT_TRUE(rig.waitForState(schema::JobState::Failed, 10));
  EXPECT_EQ(errorCode(rig.job()), "internal_error");

  rig.behave("cp \"" + (rig.root() / "good-result.json").string() +
             "\" \"$out/result.json\"\nexit 0\n");
  rig.submit();
  ASSERT_TRUE(rig.waitForState(schema::JobState::Succeeded, 10)) << rig.job().error;
  // the failed attempt's files are kept aside, not read
  EXPECT_NE(readText(rig.jobDir() / "attempt-1" / "result.json").find("transient"),
            std::string::npos);
  EXPECT_NE(readText(rig.jobDir() / "attempt-1" / "worker.log").find("first attempt"),
            std::string::npos);
  EXPECT_EQ(readText(rig.jobDir() / "result.json"), goodResult());
}

TEST(JobManager, AWorkerOutOfSpaceFailsTheJobWithDiskFull) {
  Rig rig;
  rig.behave("echo 'granular-worker: cannot write x: No space left on device' >&2\nexit 4\n");
  rig.submit();
  ASSERT_TRUE(rig.waitForState(schema::JobState::Failed, 10));
  const auto job = rig.job();
  EXPECT_EQ(errorCode(job), "disk_full") << job.error;
  EXPECT_NE(job.error.find("No space left on device"), std::string::npos) << job.error;
  EXPECT_EQ(job.attempts, 0);  // not a crash: not retried
}

TEST(JobManager, NoJobStartsBelowTheFreeSpaceReserve) {
  Rig rig([](JobManagerConfig& c) { c.minFreeBytes = std::uint64_t{1} << 62; });
  rig.submit();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(rig.job().state, schema::JobState::Queued);
  const std::string reason = rig.jobs->queueHeldReason();
  EXPECT_NE(reason.find("waiting for free space"), std::string::npos) << reason;
  EXPECT_NE(reason.find("--min-free-space"), std::string::npos) << reason;
  EXPECT_FALSE(fs::exists(rig.jobDir() / "spec.json"));
}

TEST(JobManager, TheReaperEndsARunningRowThatHasNoWorker) {
  // the reserve keeps the scheduler from starting it: only the reaper touches the job
  Rig rig([](JobManagerConfig& c) {
    c.minFreeBytes = std::uint64_t{1} << 62;
    c.maxAttempts = 2;
  });
  rig.submit();
  // a row that says running, with a worker pid that is no process (as a runner that died
  // without recording the job's end leaves it)
  ASSERT_TRUE(rig.store->markRunning(kJobId, "local", std::int64_t{1} << 40));
  ASSERT_TRUE(rig.waitFor(
      [](const auto& j) { return j.state == schema::JobState::Queued && j.attempts == 1; }, 3))
      << schema::jobStateName(rig.job().state) << " attempts " << rig.job().attempts;
  ASSERT_TRUE(rig.store->markRunning(kJobId, "local", std::nullopt));
  ASSERT_TRUE(rig.waitForState(schema::JobState::Failed, 3));
  const auto job = rig.job();
  EXPECT_EQ(errorCode(job), "worker_lost") << job.error;
  EXPECT_EQ(job.attempts, 2);
  EXPECT_NE(job.error.find("giving up"), std::string::npos) << job.error;
}

TEST(DiskSpace, ParsesByteSizes) {
  EXPECT_EQ(parseByteSize("0"), 0u);
  EXPECT_EQ(parseByteSize("4096"), 4096u);
  EXPECT_EQ(parseByteSize("256M"), std::uint64_t{256} << 20);
  EXPECT_EQ(parseByteSize("256MiB"), std::uint64_t{256} << 20);
  EXPECT_EQ(parseByteSize("1.5G"), std::uint64_t{3} << 29);
  EXPECT_EQ(parseByteSize("8k"), 8192u);
  EXPECT_EQ(parseByteSize("2 TB"), std::uint64_t{2} << 40);
  for (const char* bad : {"", "M", "-1", "12Q", "1.2.3", "5 MiBs"}) {
    EXPECT_THROW(parseByteSize(bad), std::invalid_argument) << bad;
  }
  EXPECT_EQ(formatBytes(512), "512 B");
  EXPECT_EQ(formatBytes(std::uint64_t{3} << 20), "3.0 MiB");
  EXPECT_TRUE(freeBytes(fs::temp_directory_path()).has_value());
}

TEST(DiskSpace, TellsAFullDiskFromOtherErrors) {
  EXPECT_TRUE(
      isDiskFull(schema::FileWriteError("cannot write x: No space left on device", ENOSPC)));
  EXPECT_FALSE(isDiskFull(schema::FileWriteError("cannot create x: Permission denied", EACCES)));
  EXPECT_TRUE(isDiskFull(schema::StoreError(13, "step: database or disk is full")));  // SQLITE_FULL
  EXPECT_TRUE(isDiskFull(schema::StoreError(778, "step: disk I/O error", ENOSPC)));
  EXPECT_FALSE(isDiskFull(schema::StoreError(5, "step: database is locked")));  // SQLITE_BUSY
  EXPECT_TRUE(isDiskFull(fs::filesystem_error(
      "create_directories", "/x", std::make_error_code(std::errc::no_space_on_device))));
  EXPECT_FALSE(isDiskFull(std::runtime_error("no space left on device")));
}
