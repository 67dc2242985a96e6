// StepBarrier (the multi-threaded step's barrier): every thread's writes before a barrier are
// seen after it by all, in many rounds, with more threads than cores, and when the others have
// gone to sleep waiting for a late thread.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "StepBarrier.hpp"

namespace {

using granular::engine::StepBarrier;

/// Runs `threads` threads for `rounds` rounds: each writes its slot, passes the barrier, checks
/// every slot, passes it again. `late`: thread 0 sleeps this long before its first arrival of
/// every 100th round (the others spin out and sleep). Returns the stale slots seen.
long staleReads(int threads, int rounds, std::chrono::microseconds late) {
  StepBarrier barrier(threads);
  std::vector<int> slot(static_cast<std::size_t>(threads), -1);
  std::atomic<long> stale{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      long mine = 0;
      for (int r = 0; r < rounds; ++r) {
        slot[static_cast<std::size_t>(t)] = r;  // plain writes, ordered by the barrier alone
        if (t == 0 && late.count() > 0 && r % 100 == 0) std::this_thread::sleep_for(late);
        barrier.arriveAndWait();
        for (const int s : slot) mine += s != r ? 1 : 0;
        barrier.arriveAndWait();
      }
      stale += mine;
    });
  }
  for (std::thread& th : pool) th.join();
  return stale.load();
}

TEST(StepBarrier, WritesBeforeItAreSeenAfterItByEveryThread) {
  EXPECT_EQ(staleReads(2, 20000, std::chrono::microseconds(0)), 0);
  EXPECT_EQ(staleReads(3, 10000, std::chrono::microseconds(0)), 0);
}

TEST(StepBarrier, MoreThreadsThanCoresGetThrough) {
  const int threads = 4 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(staleReads(threads, 2000, std::chrono::microseconds(0)), 0);
}

TEST(StepBarrier, SleepingThreadsAreWokenByALateOne) {
  // 2 ms late: far beyond the spin, so the others sleep in the kernel and must be woken
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(staleReads(3, 1000, std::chrono::microseconds(2000)), 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(seconds, 0.02);  // ten late arrivals of 2 ms happened
}

TEST(StepBarrier, OneThreadPassesAlone) {
  EXPECT_EQ(staleReads(1, 1000, std::chrono::microseconds(0)), 0);
}

}  // namespace
