#include "progress.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <unistd.h>

namespace circlecal::app {

std::string progress_bar_line(const std::string& label, int done, int total, double elapsed_s, int width) {
  const int filled = total > 0 ? static_cast<int>(static_cast<long long>(width) * std::clamp(done, 0, total) / total) : 0;
  char tail[96];
  std::snprintf(tail, sizeof tail, "] %d/%d images  %.1f s", done, total, elapsed_s);
  return label + " [" + std::string(filled, '#') + std::string(width - filled, '.') + tail;
}

std::function<void(int, int)> progress_bar(std::FILE* out, const std::string& label, const ProgressBarOptions& options) {
  using Clock = std::chrono::steady_clock;
  struct State {
    Clock::time_point start = Clock::now();
    double last_drawn_s = -1.0;  // < 0: not drawn yet
  };
  auto state = std::make_shared<State>();
  return [out, label, options, state](int done, int total) {
    const double t = std::chrono::duration<double>(Clock::now() - state->start).count();
    const bool last = done >= total;
    if (t < options.delay_s) return;
    if (!last && state->last_drawn_s >= 0.0 && t - state->last_drawn_s < options.min_interval_s) return;
    state->last_drawn_s = t;
    std::fprintf(out, "\r%s%s", progress_bar_line(label, done, total, t).c_str(), last ? "\n" : "");
    std::fflush(out);
  };
}

std::function<void(int, int)> progress_bar_on_terminal(const std::string& label) {
  if (!isatty(fileno(stderr))) return {};
  return progress_bar(stderr, label);
}

}  // namespace circlecal::app
