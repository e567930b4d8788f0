#pragma once
/// \file The wall-clock execution meter for --realtime runs (the firmware only sees the
/// ExecutionMeter interface; the steady clock is read here, in tools/).
#include <chrono>

#include "firmware/task.hpp"

namespace rowfeed::tools {

class SteadyMeter final : public firmware::ExecutionMeter {
 public:
  void start() override { t0_ = std::chrono::steady_clock::now(); }
  hal::Duration stop() override {
    return std::chrono::duration_cast<hal::Duration>(std::chrono::steady_clock::now() - t0_);
  }

 private:
  std::chrono::steady_clock::time_point t0_{};
};

}  // namespace rowfeed::tools
