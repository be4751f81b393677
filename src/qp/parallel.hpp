// Private: the small concurrency, timing and bookkeeping helpers the solvers share.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace bbw::detail {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Worker count for a request (0: all hardware threads).
inline int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw ? static_cast<int>(hw) : 1;
}

// Runs f(j, worker) for every j in [0, k) on `threads` workers, dynamically scheduled
// (handles differ widely in cost).
// The first exception a worker throws stops the others from taking more work and is
// rethrown here once all have joined.
template <class F>
void parallel_for(int k, int threads, F&& f) {
  if (threads <= 1 || k <= 1) {
    for (int j = 0; j < k; ++j) f(j, 0);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int worker) {
    for (int j = next++; j < k; j = next++) {
      try {
        f(j, worker);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = k;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work, t);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// FNV-1a hash of an active-set labelling, to detect a cycling iteration.
inline std::uint64_t hash_labels(const std::vector<char>& s,
                                 std::uint64_t h = 1469598103934665603ull) {
  for (char c : s) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

}  // namespace bbw::detail
