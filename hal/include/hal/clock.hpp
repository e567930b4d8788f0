#pragma once
/// \file Time as the scan task sees it.
#include <chrono>
#include <cstdint>

namespace rowfeed::hal {

/// Time since the run started, in integer nanoseconds. Integer so that a simulated run
/// accumulates no rounding and is bit-identical whatever the pacing.
using Duration = std::chrono::nanoseconds;

/// Seconds as a double, for models that integrate in SI units.
constexpr double to_seconds(Duration d) { return static_cast<double>(d.count()) * 1e-9; }
/// Nanoseconds from seconds, rounded to the nearest nanosecond.
constexpr Duration from_seconds(double s) {
  return Duration{static_cast<std::int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5))};
}

/// The clock that paces the scan task. Only the task holds one; it passes `now` down to the
/// program and the backend, which never read a clock of their own.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Time since start.
  virtual Duration now() const = 0;
  /// Block until `deadline` (real time) or jump to it (simulation). Returns the time reached,
  /// which a real-time clock may put after the deadline (lateness).
  virtual Duration wait_until(Duration deadline) = 0;
};

}  // namespace rowfeed::hal
