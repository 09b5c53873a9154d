#include "server/cli/progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace facet::cli {

ProgressBar::ProgressBar(bool enabled)
    : enabled_(enabled && ::isatty(STDERR_FILENO)), start_(std::chrono::steady_clock::now()), last_() {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::finish() {
  if (drawn_) std::fprintf(stderr, "\r\033[2K");
  drawn_ = false;
}

void ProgressBar::on_update(std::string_view stage, double fraction) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (drawn_ && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int width = 30, filled = static_cast<int>(fraction * width);
  std::string bar(filled, '#');
  bar.append(width - filled, '-');
  char eta[32] = "";
  if (fraction > 0.01 && fraction < 1.0) std::snprintf(eta, sizeof eta, " ETA %.0fs", elapsed * (1 - fraction) / fraction);
  std::fprintf(stderr, "\r\033[2K[%s] %3.0f%% %.*s%s", bar.c_str(), fraction * 100, static_cast<int>(stage.size()), stage.data(), eta);
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace facet::cli
