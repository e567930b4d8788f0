#pragma once
/// \file The simulation clock: time moves only when the scan task waits, and then jumps.
#include <algorithm>

#include "hal/clock.hpp"

namespace rowfeed::hal::sim {

/// A clock that jumps to each deadline at once, so a simulated run goes as fast as the host
/// computes and is bit-identical whatever the host. Integer nanoseconds; never goes backwards.
class SimClock : public hal::Clock {
 public:
  SimClock() = default;
  explicit SimClock(Duration start) : now_(start) {}
  Duration now() const override { return now_; }
  /// Jump to `deadline` (a deadline in the past leaves the time where it is).
  Duration wait_until(Duration deadline) override {
    now_ = std::max(now_, deadline);
    return now_;
  }

 private:
  Duration now_{0};
};

}  // namespace rowfeed::hal::sim
