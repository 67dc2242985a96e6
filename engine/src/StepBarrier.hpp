#pragma once
// The barrier between the parts of a multi-threaded step.

#include <atomic>
#include <cstdint>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace granular::engine {

/// A reusable barrier for the step loop's threads: it spins briefly, since on free cores the
/// threads of a step arrive within microseconds of each other, then sleeps in the kernel
/// (std::atomic::wait, a futex on Linux), so a thread that waits for one that lost its core
/// does not hold a core itself. OpenMP's own barrier (GNU libgomp) spins some 300 000 times
/// before it sleeps: two 2-thread runs sharing 2 cores (granulard --jobs 2 --threads 2 on a
/// 2-core machine, or two tests at once) each took 4-16x as long as alone; with this, 2.6x
/// (taking turns would be 2x).
/// Every thread's writes before its arrival are seen by every thread after the barrier.
class StepBarrier {
 public:
  explicit StepBarrier(int threads) : m_threads(threads) {}
  StepBarrier(const StepBarrier&) = delete;
  StepBarrier& operator=(const StepBarrier&) = delete;

  void arriveAndWait() {
    const std::uint32_t generation = m_generation.load(std::memory_order_acquire);
    if (m_arrived.fetch_add(1, std::memory_order_acq_rel) + 1 == m_threads) {
      m_arrived.store(0, std::memory_order_relaxed);  // before the release below
      m_generation.store(generation + 1, std::memory_order_seq_cst);
      // a sleeper counts itself before it checks the generation (both seq_cst): either it
      // sees the new generation and does not sleep, or it is counted here and woken
      if (m_sleepers.load(std::memory_order_seq_cst) > 0) m_generation.notify_all();
      return;
    }
    for (int k = 0; k < kSpins; ++k) {
      if (m_generation.load(std::memory_order_acquire) != generation) return;
      pause();
    }
    m_sleepers.fetch_add(1, std::memory_order_seq_cst);
    while (m_generation.load(std::memory_order_seq_cst) == generation) {
      m_generation.wait(generation, std::memory_order_acquire);
    }
    m_sleepers.fetch_sub(1, std::memory_order_relaxed);
  }

  /// spins before sleeping: ~20 us on the development VM (the threads of a balanced step
  /// meet well within it; 250-1000 ran alike alone, 4000 and more slowed runs sharing cores)
  static constexpr int kSpins = 1000;

 private:
  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
  }

  const int m_threads;
  alignas(64) std::atomic<int> m_arrived{0};
  alignas(64) std::atomic<std::uint32_t> m_generation{0};
  std::atomic<int> m_sleepers{0};
};

}  // namespace granular::engine
