#pragma once
// Progress and cancellation in one object, after OpenVDB's interrupter: long operations call
// update() with their stage and the fraction done; update() throws Cancelled once cancel()
// was called (from any thread, or from a signal handler).

#include <atomic>
#include <cstddef>
#include <string_view>

#include "core/mesh/errors.h"

namespace facet {

class Progress {
 public:
  Progress() = default;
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
  //! Cancelled here, or in the progress this one reports into (SubProgress).
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed) || (parent_ && parent_->cancelled()); }
  //! Requests cancellation; safe from another thread and from a signal handler.
  void cancel() { cancelled_.store(true, std::memory_order_relaxed); }

 protected:
  //! Override to show or forward progress. Called often: keep it cheap.
  virtual void on_update(std::string_view /*stage*/, double /*fraction*/) {}
  //! A progress whose cancellation also follows `parent`'s.
  explicit Progress(const Progress* parent) : parent_(parent) {}

 private:
  std::atomic<bool> cancelled_{false};
  const Progress* parent_ = nullptr;
  static_assert(std::atomic<bool>::is_always_lock_free);
};

//! Part `index` of `count` equal parts of `outer`: fractions are mapped into that part, and
//! cancelling `outer` cancels this one (so check() inside a long step sees it at once).
class SubProgress final : public Progress {
 public:
  SubProgress(Progress& outer, std::size_t index, std::size_t count) : Progress(&outer), outer_(outer), index_(index), count_(count) {}

 protected:
  void on_update(std::string_view stage, double fraction) override {
    outer_.update(stage, (double(index_) + fraction) / double(count_));
  }

 private:
  Progress& outer_;
  std::size_t index_, count_;
};

}  // namespace facet
