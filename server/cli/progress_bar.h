#pragma once
// A Progress that draws a bar with the stage name and an ETA on stderr when it is a
// terminal (and --quiet was not given). Redraws at most ten times a second.

#include <chrono>
#include <string>

#include "core/mesh/progress.h"

namespace facet::cli {

class ProgressBar : public Progress {
 public:
  explicit ProgressBar(bool enabled);
  ~ProgressBar() override;
  //! Clears the bar line.
  void finish();

 protected:
  void on_update(std::string_view stage, double fraction) override;

 private:
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace facet::cli
