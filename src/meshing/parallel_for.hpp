// Private: a loop over many cheap, independent items (points, cells) on the hardware
// threads, for the meshing stages.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace bbw::detail {

// Runs fn(i) for i in [0, n), chunks of `chunk` items handed out in order, on at most one
// thread per `per_thread` items (all the hardware threads for a large n). The first
// exception fn throws stops the others from taking more work and is rethrown here.
template <class Index, class Fn>
void parallel_for_items(Index n, Fn fn, long per_thread = 1024, long chunk = 256) {
  const long hw = std::max(1u, std::thread::hardware_concurrency());
  const int nt = static_cast<int>(std::clamp<long>(static_cast<long>(n) / per_thread, 1, hw));
  std::atomic<long> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const long end = static_cast<long>(n);
  auto worker = [&] {
    try {
      for (long s = next.fetch_add(chunk); s < end; s = next.fetch_add(chunk))
        for (long i = s; i < std::min(end, s + chunk); ++i) fn(static_cast<Index>(i));
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = end;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < nt; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace bbw::detail
