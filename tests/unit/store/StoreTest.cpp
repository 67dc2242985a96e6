#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <string>

#include "granular/schema/Store.hpp"

namespace fs = std::filesystem;
using namespace granular::schema;

namespace {

/// A fresh temporary directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    m_path = fs::temp_directory_path() /
             ("granular-store-" + std::to_string(::getpid()) + "-" + std::to_string(s_counter++));
    fs::remove_all(m_path);
    fs::create_directories(m_path);
  }
  ~TempDir() { fs::remove_all(m_path); }
  std::string file(const std::string& name) const { return (m_path / name).string(); }

 private:
  static inline int s_counter = 0;
  fs::path m_path;
};

NewJob makeJob(const std::string& id, std::int64_t seed) {
  NewJob j;
  j.id = id;
  j.hash = id + "-hash";
  j.params = "{\"seed\":" + std::to_string(seed) + "}";
  j.analysis = "{}";
  j.engineVersion = "test";
  j.seed = seed;
  j.sweep = "{}";
  return j;
}

StudyRecord makeStudy(const std::string& id) {
  StudyRecord s;
  s.id = id;
  s.name = id;
  s.spec = "{}";
  return s;
}

/// Raw SQL through the C API, for setting up old schema versions in migration tests.
void rawExec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

}  // namespace

TEST(StoreMigrations, FreshDatabaseIsAtLatestVersion) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  EXPECT_EQ(store.schemaVersion(), Store::latestVersion());
  EXPECT_GE(Store::latestVersion(), 2);
}

TEST(StoreMigrations, UpgradesFromEveryEarlierVersionKeepingData) {
  for (int from = 0; from < Store::latestVersion(); ++from) {
    SCOPED_TRACE("from version " + std::to_string(from));
    TempDir dir;
    const std::string path = dir.file("db.sqlite");
    Store::migrateTo(path, from);
    if (from >= 1) {
      // rows as a version-1 daemon would have written them
      rawExec(path,
              "INSERT INTO studies (id, name, spec, created_at) VALUES ('s1', 'old', '{}', 1);"
              "INSERT INTO jobs (id, hash, params, engine_version, seed, created_at, state) "
              "VALUES ('j1', 'h1', '{}', 'old', 7, 1, 'succeeded');"
              "INSERT INTO study_jobs (study, job, position, sweep) VALUES (1, 1, 0, '{}');"
              "INSERT INTO contacts (job, seq, i, j, kind, fnx, fny, fnz, ftx, fty, ftz, cx, cy, "
              "cz, overlap) VALUES (1, 0, 3, 4, 'pp', 1, 2, 3, 0, 0, 0, 0.5, 0.5, 0.5, 0.01);");
    }
    Store store(path);
    EXPECT_EQ(store.schemaVersion(), Store::latestVersion());
    if (from >= 1) {
      auto job = store.job("j1");
      ASSERT_TRUE(job);
      EXPECT_EQ(job->seed, 7);
      EXPECT_EQ(job->state, JobState::Succeeded);
      EXPECT_EQ(store.contactCount("j1"), 1);
      auto cursor = store.contacts("j1");
      Contact c;
      ASSERT_TRUE(cursor->next(c));
      EXPECT_EQ(c.i, 3);
      EXPECT_DOUBLE_EQ(c.normalForce[2], 3.0);
    }
    EXPECT_TRUE(store.plotNames("j1").empty());
  }
}

TEST(StoreMigrations, RefusesNewerDatabase) {
  TempDir dir;
  const std::string path = dir.file("db.sqlite");
  { Store store(path); }
  rawExec(path, "PRAGMA user_version = 999");
  EXPECT_THROW(Store store(path), StoreError);
}

TEST(StoreStudies, IdenticalJobsAreReused) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  auto first = store.insertStudy(makeStudy("a"), {makeJob("j1", 1), makeJob("j2", 2)});
  EXPECT_TRUE(first.studyCreated);
  EXPECT_EQ(first.newJobs, 2);
  auto again = store.insertStudy(makeStudy("a"), {makeJob("j1", 1), makeJob("j2", 2)});
  EXPECT_FALSE(again.studyCreated);
  EXPECT_EQ(again.newJobs, 0);
  auto other = store.insertStudy(makeStudy("b"), {makeJob("j2", 2), makeJob("j3", 3)});
  EXPECT_EQ(other.newJobs, 1);
  EXPECT_EQ(other.reusedJobs, 1);
  EXPECT_EQ(store.jobs({}).size(), 3u);
  EXPECT_EQ(store.studiesOfJob("j2").size(), 2u);
  EXPECT_EQ(store.studyMembers("b").size(), 2u);
  JobFilter byStudy;
  byStudy.studyId = "a";
  EXPECT_EQ(store.jobs(byStudy).size(), 2u);
}

TEST(StoreStudies, ListsNewestFirstAndDeleteKeepsSharedJobs) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  store.insertStudy(makeStudy("a"), {makeJob("j1", 1), makeJob("j2", 2)});
  store.insertStudy(makeStudy("b"), {makeJob("j2", 2), makeJob("j3", 3)});
  ASSERT_EQ(store.studies(1).size(), 1u);
  EXPECT_EQ(store.studies(1)[0].id, "b");
  JobFilter one;
  one.limit = 1;
  EXPECT_EQ(store.jobs(one)[0].id, "j3");

  EXPECT_FALSE(store.deleteStudy("nope").has_value());
  const auto deleted = store.deleteStudy("a");
  ASSERT_TRUE(deleted.has_value());
  EXPECT_EQ(deleted->deletedJobs, std::vector<std::string>{"j1"});
  EXPECT_EQ(deleted->keptJobs, std::vector<std::string>{"j2"});
  EXPECT_FALSE(store.study("a").has_value());
  EXPECT_FALSE(store.job("j1").has_value());
  EXPECT_EQ(store.studiesOfJob("j2"), std::vector<std::string>{"b"});
  EXPECT_EQ(store.jobs({}).size(), 2u);
}

TEST(StoreQueue, RoundRobinAcrossStudies) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  store.insertStudy(makeStudy("big"), {makeJob("b1", 1), makeJob("b2", 2), makeJob("b3", 3)});
  store.insertStudy(makeStudy("small"), {makeJob("s1", 11), makeJob("s2", 12)});
  std::vector<std::string> order;
  while (auto next = store.nextQueued()) {
    order.push_back(next->id);
    ASSERT_TRUE(store.markRunning(next->id, "local", 1));
  }
  EXPECT_EQ(order, (std::vector<std::string>{"b1", "s1", "b2", "s2", "b3"}));
}

TEST(StoreQueue, PicksOnlyJobsOfExecutorsWithRoom) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  NewJob onSlurm = makeJob("s1", 1);
  onSlurm.executorRequest = R"({"kind":"slurm","partition":"debug"})";
  store.insertStudy(makeStudy("a"), {makeJob("l1", 2), onSlurm, makeJob("l2", 3)});
  EXPECT_EQ(store.job("s1")->executorRequest, R"({"kind":"slurm","partition":"debug"})");
  EXPECT_TRUE(store.job("l1")->executorRequest.empty());
  // only Slurm has room: the one Slurm job, though it is not first in sweep order
  auto next = store.nextQueued({"slurm"}, "local");
  ASSERT_TRUE(next);
  EXPECT_EQ(next->id, "s1");
  ASSERT_TRUE(store.markRunning("s1", "slurm", std::nullopt, 1234));
  EXPECT_FALSE(store.nextQueued({"slurm"}, "local"));
  // jobs without a request follow the daemon's default
  next = store.nextQueued({"slurm"}, "slurm");
  ASSERT_TRUE(next);
  EXPECT_EQ(next->id, "l1");
  EXPECT_EQ(store.nextQueued({"local"}, "local")->id, "l1");
  const auto running = store.job("s1");
  EXPECT_EQ(running->executor, "slurm");
  EXPECT_EQ(*running->slurmJobId, 1234);
  EXPECT_FALSE(running->workerPid);
  store.requeue("s1", false);  // a requeued job forgets its Slurm job
  EXPECT_FALSE(store.job("s1")->slurmJobId);
}

TEST(StoreJobs, LifecycleTransitions) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  store.insertStudy(makeStudy("a"), {makeJob("j1", 1)});
  ASSERT_TRUE(store.markRunning("j1", "local", 42));
  store.updateProgress("j1", {10, 100, 0.1, 1e-3, 5e5});
  auto job = store.job("j1");
  EXPECT_EQ(job->state, JobState::Running);
  EXPECT_EQ(*job->workerPid, 42);
  EXPECT_DOUBLE_EQ(job->progress, 0.1);
  EXPECT_EQ(store.runningJobs().size(), 1u);
  store.requeue("j1", true);
  EXPECT_EQ(store.job("j1")->attempts, 1);
  EXPECT_EQ(store.job("j1")->state, JobState::Queued);
  EXPECT_TRUE(store.markCancelled("j1"));
  EXPECT_FALSE(store.markCancelled("j1"));
  EXPECT_EQ(store.jobCounts()[JobState::Cancelled], 1);
  // a resubmission queues a cancelled job again
  auto again = store.insertStudy(makeStudy("a"), {makeJob("j1", 1)});
  EXPECT_EQ(again.requeuedJobs, 1);
  EXPECT_EQ(store.job("j1")->state, JobState::Queued);
}

TEST(StoreIngest, RollsBackUnlessCommitted) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  store.insertStudy(makeStudy("a"), {makeJob("j1", 1)});
  Contact c;
  c.i = 1;
  c.j = 2;
  {
    auto ingest = store.beginIngest("j1");
    ingest->addContact(c);
  }
  EXPECT_EQ(store.contactCount("j1"), 0);
  EXPECT_FALSE(store.result("j1"));
  ASSERT_TRUE(store.markRunning("j1", "local", 1));
  {
    auto ingest = store.beginIngest("j1");
    ingest->addContact(c);
    c.kind = ContactKind::ParticleWall;
    c.wall = WallKind::Base;
    c.j = -1;
    ingest->addContact(c);
    Particle p;
    p.id = 1;
    ingest->addParticle(p);
    ingest->addStatistic("pfn", "{\"f\":[1]}");
    ingest->addPlot("pfn", "<svg/>");
    EXPECT_TRUE(ingest->commit("succeeded", "{}", "{\"n\":1}", "{}", "[\"bulk holds 6\"]"));
  }
  EXPECT_EQ(store.contactCount("j1"), 2);
  EXPECT_EQ(store.job("j1")->state, JobState::Succeeded);
  auto result = store.result("j1");
  ASSERT_TRUE(result);
  EXPECT_EQ(result->statistics.size(), 1u);
  EXPECT_EQ(result->warnings, "[\"bulk holds 6\"]");
  EXPECT_EQ(*store.plot("j1", "pfn"), "<svg/>");
  auto cursor = store.contacts("j1");
  Contact read;
  ASSERT_TRUE(cursor->next(read));
  EXPECT_EQ(read.kind, ContactKind::ParticleParticle);
  ASSERT_TRUE(cursor->next(read));
  EXPECT_EQ(read.kind, ContactKind::ParticleWall);
  EXPECT_EQ(read.wall, WallKind::Base);
  EXPECT_EQ(read.j, -1);
  EXPECT_FALSE(cursor->next(read));
}

TEST(StoreQuery, SelectsAndLimitsRows) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  store.insertStudy(makeStudy("a"), {makeJob("j1", 1), makeJob("j2", 2)});
  auto ok = store.readOnlyQuery("SELECT id, seed FROM jobs ORDER BY id", {});
  ASSERT_TRUE(ok.ok()) << ok.errorMessage;
  EXPECT_EQ(ok.rowsJson, "[[\"j1\",1],[\"j2\",2]]");
  QueryLimits one;
  one.maxRows = 1;
  auto truncated = store.readOnlyQuery("SELECT id FROM jobs", one);
  EXPECT_TRUE(truncated.truncated);
  EXPECT_EQ(truncated.rowCount, 1);
}

TEST(StoreQuery, RefusesWritesAndStopsRunaways) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  for (const char* sql :
       {"INSERT INTO studies (id, name, spec, created_at) VALUES ('x', 'x', '{}', 0)",
        "UPDATE jobs SET state = 'failed'", "DELETE FROM jobs", "DROP TABLE jobs",
        "ATTACH DATABASE '/tmp/x.sqlite' AS x", "PRAGMA user_version = 5",
        "PRAGMA journal_mode = DELETE", "CREATE TABLE t (x)", "BEGIN",
        "WITH x AS (SELECT 1) DELETE FROM jobs"}) {
    auto out = store.readOnlyQuery(sql, {});
    EXPECT_EQ(out.errorCode, "forbidden_sql") << sql;
  }
  EXPECT_EQ(store.readOnlyQuery("SELECT 1; DELETE FROM jobs", {}).errorCode, "invalid_sql");
  EXPECT_EQ(store.readOnlyQuery("SELEC 1", {}).errorCode, "invalid_sql");
  QueryLimits quick;
  quick.maxSeconds = 0.2;
  auto runaway = store.readOnlyQuery(
      "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT COUNT(*) FROM c",
      quick);
  EXPECT_EQ(runaway.errorCode, "query_timeout");
  EXPECT_TRUE(store.readOnlyQuery("SELECT COUNT(*) FROM jobs", {}).ok());
}

TEST(StoreWal, CheckpointTruncatesTheLog) {
  TempDir dir;
  Store store(dir.file("db.sqlite"));
  std::vector<NewJob> jobs;
  for (int k = 0; k < 200; ++k) {
    std::string id = "j";
    id += std::to_string(k);  // not "j" + ...: GCC 12 warns (-Wrestrict) on that, wrongly
    jobs.push_back(makeJob(id, k));
  }
  store.insertStudy(makeStudy("wal"), jobs);
  const fs::path wal = dir.file("db.sqlite-wal");
  ASSERT_TRUE(fs::exists(wal));
  EXPECT_GT(fs::file_size(wal), 0u);
  EXPECT_TRUE(store.checkpointWal());
  EXPECT_EQ(fs::file_size(wal), 0u);
  EXPECT_EQ(store.jobs({}).size(), 200u);  // nothing lost in the fold
}
