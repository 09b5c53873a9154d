#pragma once
// The timing rule every bench program uses: the best of `reps` runs, in seconds.

#include <algorithm>
#include <chrono>
#include <functional>

namespace facet::bench {

inline double best_seconds(int reps, const std::function<void()>& fn) {
  double best = 1e30;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

}  // namespace facet::bench
