// The query pool of Store::readOnlyQuery: the function allow-list, the bounded queue, the
// deadline that counts the time in the queue, the result-size limit and the pool's settings.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>

#include "granular/schema/Store.hpp"

namespace fs = std::filesystem;
using namespace granular::schema;

namespace {

constexpr const char* kRunaway =
    "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT COUNT(*) FROM c";

/// A fresh store in its own temporary directory, removed afterwards.
class PoolStore {
 public:
  PoolStore() {
    m_dir = fs::temp_directory_path() /
            ("granular-querypool-" + std::to_string(::getpid()) + "-" + std::to_string(s_next++));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
    store = std::make_unique<Store>((m_dir / "db.sqlite").string());
  }
  ~PoolStore() {
    store.reset();
    fs::remove_all(m_dir);
  }
  std::unique_ptr<Store> store;

 private:
  static inline int s_next = 0;
  fs::path m_dir;
};

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

TEST(QueryPool, RefusesFunctionsOutsideTheAllowListByName) {
  PoolStore s;
  for (const auto& [sql, name] : std::initializer_list<std::pair<const char*, const char*>>{
           {"SELECT length(printf('%.*c', 2000000000, 'a'))", "printf"},
           {"SELECT format('%d', 1)", "format"},
           {"SELECT hex(fts3_tokenizer('simple'))", "fts3_tokenizer"},
           {"SELECT load_extension('libc.so.6')", "load_extension"},
           {"SELECT instr('abc', 'b')", "instr"},
           {"SELECT sqlite_version()", "sqlite_version"}}) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto out = s.store->readOnlyQuery(sql, {});
    EXPECT_EQ(out.errorCode, "forbidden_sql") << sql;
    EXPECT_NE(out.errorMessage.find(std::string("function ") + name + "()"), std::string::npos)
        << out.errorMessage;
    EXPECT_LT(secondsSince(t0), 0.5) << sql;
  }
  const auto ok = s.store->readOnlyQuery(
      "SELECT count(*), abs(-2), round(sqrt(16.0)), json_extract('{\"a\":3}', '$.a'), "
      "'{\"b\":4}' ->> 'b', upper('x') LIKE 'X', coalesce(NULL, 5), typeof(1.5) FROM jobs",
      {});
  ASSERT_TRUE(ok.ok()) << ok.errorMessage;
  EXPECT_EQ(ok.rowsJson, "[[0,2,4,3,4,1,5,\"real\"]]");
}

TEST(QueryPool, AnswersBusyWhenWorkersAndQueueAreFull) {
  PoolStore s;
  s.store->configureQueries({1, 0});
  QueryLimits slow;
  slow.maxSeconds = 1.0;
  auto running =
      std::async(std::launch::async, [&] { return s.store->readOnlyQuery(kRunaway, slow); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  const auto busy = s.store->readOnlyQuery("SELECT 1", {});
  EXPECT_EQ(busy.errorCode, "query_busy") << busy.errorMessage;
  EXPECT_LT(secondsSince(t0), 0.1);
  EXPECT_EQ(running.get().errorCode, "query_timeout");
  // the caller may give up before the worker ends (a loaded machine): the worker frees soon
  QueryOutcome after;
  for (int attempt = 0; attempt < 100; ++attempt) {
    after = s.store->readOnlyQuery("SELECT 1", {});
    if (after.errorCode != "query_busy") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(after.ok()) << after.errorCode << ": " << after.errorMessage;
}

TEST(QueryPool, TimeInTheQueueCountsAgainstTheLimit) {
  PoolStore s;
  s.store->configureQueries({1, 1});
  QueryLimits slow;
  slow.maxSeconds = 1.5;
  auto running =
      std::async(std::launch::async, [&] { return s.store->readOnlyQuery(kRunaway, slow); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  QueryLimits quick;
  quick.maxSeconds = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  const auto queued = s.store->readOnlyQuery("SELECT 1", quick);
  const double waited = secondsSince(t0);
  EXPECT_EQ(queued.errorCode, "query_timeout");
  EXPECT_GT(waited, 0.25);
  EXPECT_LT(waited, 0.9);
  const auto first = running.get();
  EXPECT_EQ(first.errorCode, "query_timeout");
}

TEST(QueryPool, StopsAtTheLimitAndBoundsTheResult) {
  PoolStore s;
  QueryLimits limits;
  limits.maxSeconds = 0.5;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(s.store->readOnlyQuery(kRunaway, limits).errorCode, "query_timeout");
  EXPECT_NEAR(secondsSince(t0), 0.5, 0.3);
  limits.maxResultBytes = 1000;
  const auto big = s.store->readOnlyQuery(
      "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 1000) "
      "SELECT x FROM c",
      limits);
  EXPECT_EQ(big.errorCode, "result_too_large") << big.errorMessage;
}

TEST(QueryPool, SettingsAreCheckedAndFixedOnceStarted) {
  PoolStore s;
  EXPECT_THROW(s.store->configureQueries({0, 1}), std::invalid_argument);
  EXPECT_THROW(s.store->configureQueries({1, -1}), std::invalid_argument);
  s.store->configureQueries({3, 0});
  EXPECT_TRUE(s.store->readOnlyQuery("SELECT 1", {}).ok());
  EXPECT_THROW(s.store->configureQueries({2, 2}), std::logic_error);
}
