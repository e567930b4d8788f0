#pragma once
/// \file The real-time clock: the scan paced to wall time by a Boost.Asio steady_timer with
/// absolute deadlines (a late scan does not shift the ones after it).
#include <chrono>
#include <cstdint>
#include <memory>

#include "hal/clock.hpp"

namespace rowfeed::hal::realtime {

class AsioClock : public hal::Clock {
 public:
  AsioClock();
  ~AsioClock() override;
  AsioClock(const AsioClock&) = delete;
  AsioClock& operator=(const AsioClock&) = delete;
  /// Wall time since construction (steady clock), ns.
  Duration now() const override;
  /// Sleep on the timer until `deadline` (since construction); returns now() on waking.
  /// A deadline already past returns at once. Records the lateness (reached - deadline).
  Duration wait_until(Duration deadline) override;

  std::uint64_t waits() const { return waits_; }
  Duration max_lateness() const { return max_late_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::chrono::steady_clock::time_point start_;
  std::uint64_t waits_ = 0;
  Duration max_late_{};
};

}  // namespace rowfeed::hal::realtime
