#pragma once
// Progress and cancellation in one object, after OpenVDB's interrupter: long operations call
// update() with their stage and the fraction done; update() throws Cancelled once cancel()
// was called (from any thread, or from a signal handler).

#include <atomic>
#include <string_view>

#include "core/mesh/errors.h"

namespace facet {

class Progress {
 public:
  virtual ~Progress() = default;

  //! Reports that `fraction` (0..1) of `stage` is done. Throws Cancelled when cancelled.
  void update(std::string_view stage, double fraction) {
    check();
    on_update(stage, fraction);
  }
  //! Throws Cancelled when cancellation was requested.
  void check() const {
    if (cancelled()) throw Cancelled();
  }
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }
  //! Requests cancellation; safe from another thread and from a signal handler.
  void cancel() { cancelled_.store(true, std::memory_order_relaxed); }

 protected:
  //! Override to show or forward progress. Called often: keep it cheap.
  virtual void on_update(std::string_view /*stage*/, double /*fraction*/) {}

 private:
  std::atomic<bool> cancelled_{false};
  static_assert(std::atomic<bool>::is_always_lock_free);
};

}  // namespace facet
