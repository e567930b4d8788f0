#pragma once
// One progress bar for the long commands (sweep, cycletest, its --seeds study, dem --validate,
// dem --fit-surrogate): on a terminal only, on stderr, with the time elapsed and the time left
// at the mean pace so far; cleared when the last unit is done. In a pipe it draws nothing.
#include <chrono>
#include <cstddef>
#include <string>
#include <utility>

namespace rowfeed::tools {

/// Seconds as "42s" or "3m07s".
std::string clock_text(double seconds);

class ProgressBar {
 public:
  /// Draws only when enabled and stderr is a terminal. unit: what is counted ("runs").
  ProgressBar(bool enabled, std::string unit, std::string prefix = {});
  bool on() const { return on_; }
  /// done of total finished; note is printed after the times. Not thread-safe: callers on
  /// several threads hold their own lock.
  void show(std::size_t done, std::size_t total, const std::string& note = {}) const;

 private:
  bool on_;
  std::string unit_, prefix_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace rowfeed::tools
