// Runs body(i) for i in [0, n) on `threads` threads (the calling thread included), handing
// out indices one at a time. Results must not depend on which thread ran which index.
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace facesculpt {

template <class F>
void parallel_for(int n, int threads, F&& body) {
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i; (i = next++) < n;) body(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, std::min(threads, n)); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

}  // namespace facesculpt
