#pragma once
/// \file The wall-clock execution meter for --realtime runs (the firmware only sees the
/// ExecutionMeter interface; the steady clock is read here, in tools/).
#include <chrono>
#include <string>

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

/// Asks the OS for real-time treatment of this process: mlockall (no page faults in the
/// loop) and SCHED_FIFO at `priority` (1..99; 0 asks for nothing). Returns what it got, as a
/// line to print ("SCHED_FIFO 80, memory locked", or why not); never throws: without the
/// permission the run goes on with the normal scheduler.
struct RealtimeGrant {
  bool fifo = false;
  bool locked = false;
  std::string note;
};
RealtimeGrant request_realtime(int priority);

}  // namespace rowfeed::tools
