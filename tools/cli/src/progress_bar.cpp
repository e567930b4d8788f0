#include "progress_bar.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace rowfeed::tools {

std::string clock_text(double seconds) {
  char b[32];
  const long t = std::lround(std::max(seconds, 0.0));
  if (t >= 60) std::snprintf(b, sizeof b, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(b, sizeof b, "%lds", t);
  return b;
}

ProgressBar::ProgressBar(bool enabled, std::string unit, std::string prefix)
    : on_(enabled && isatty(STDERR_FILENO) == 1),
      unit_(std::move(unit)),
      prefix_(std::move(prefix)),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::show(std::size_t done, std::size_t total, const std::string& note) const {
  if (!on_) return;
  constexpr int kWidth = 30;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int filled = total ? static_cast<int>(kWidth * std::min(done, total) / total) : kWidth;
  // The time left at the mean pace of the units done ("--" before the first).
  const std::string left =
      done > 0 ? clock_text(elapsed / static_cast<double>(done) * static_cast<double>(total - std::min(done, total)))
               : std::string("--");
  const std::string line = "\r" + prefix_ + "[" + std::string(static_cast<std::size_t>(filled), '#') +
                           std::string(static_cast<std::size_t>(kWidth - filled), ' ') + "] " + std::to_string(done) +
                           "/" + std::to_string(total) + " " + unit_ + ", " + clock_text(elapsed) + " elapsed, " +
                           left + " left" + note + "   ";
  std::fputs(line.c_str(), stderr);
  if (done >= total) std::fprintf(stderr, "\r%*s\r", static_cast<int>(line.size()), "");
  std::fflush(stderr);
}

}  // namespace rowfeed::tools
