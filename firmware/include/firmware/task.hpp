#pragma once
/// \file The cyclic task: OB1 run at a fixed period against absolute deadlines, with a scan
/// watchdog and the HAL fault reaction.
///
/// One scan at t = clock.now():
///   io.read(t, period); HAL status not ok -> alarm HAL_FAULT (text = backend message), safe;
///   meter.start(); program.update(t, period); exec = meter.stop();
///   exec > period -> stats.overruns; exec > watchdog -> alarm SCAN_WATCHDOG, safe;
///   io.write(t, period)  (so a trip puts the outputs safe in this very scan's write);
///   HAL status checked again (a failed write); clock.wait_until(start + (n + 1) * period).
/// Deadlines are absolute from the first scan's time, so errors do not accumulate; a late
/// scan is followed by scans back to back until the schedule is caught up (a simulation
/// backend advances its plant by `period` each scan, so skipping would desynchronise it).
///
/// The program keeps running in the safe state (outputs are overridden, not the logic), so
/// it can watch the fault and reset its chains; "safe" = io.in_safe_state().
#include <cstdint>
#include <functional>

#include "firmware/alarms.hpp"
#include "firmware/io_binding.hpp"
#include "hal/clock.hpp"

namespace rowfeed::firmware {

using namespace std::chrono_literals;

/// The program body: called once per scan between the input and the output exchange.
class Program {
 public:
  virtual ~Program() = default;
  virtual void update(Duration now, Duration period) = 0;
  /// Called once when the task goes to the safe state (watchdog, HAL fault, exception).
  virtual void on_fault(Duration /*now*/) {}
};

/// How long the program took. The firmware never reads a wall clock: simulation injects a
/// FixedCostMeter, real-time mode (tools/) one that reads the steady clock.
class ExecutionMeter {
 public:
  virtual ~ExecutionMeter() = default;
  virtual void start() = 0;
  virtual Duration stop() = 0;
};

/// Deterministic meter: every scan costs `per_scan`, plus any add_once() extra on the next.
class FixedCostMeter final : public ExecutionMeter {
 public:
  explicit FixedCostMeter(Duration per_scan = 20us) : per_scan_(per_scan) {}
  void start() override {}
  Duration stop() override {
    const Duration d = per_scan_ + extra_;
    extra_ = Duration::zero();
    return d;
  }
  /// Add `extra` to the next measurement only (a test's injected overrun).
  void add_once(Duration extra) { extra_ += extra; }
  void set_per_scan(Duration per_scan) { per_scan_ = per_scan; }

 private:
  Duration per_scan_;
  Duration extra_{};
};

struct TaskConfig {
  Duration period = 1ms;  ///< scan period (> 0)
  /// Scan watchdog, compared with the metered program time (> 0). Default 150 ms: the
  /// default maximum cycle time of S7-1200/1500 CPUs. Scans longer than `period` but within
  /// the watchdog are only counted (ScanStats::overruns).
  Duration watchdog = 150ms;
};

struct ScanStats {
  std::uint64_t scans = 0;
  Duration last_exec{};
  Duration max_exec{};
  std::uint64_t overruns = 0;        ///< scans whose program time exceeded the period
  std::uint64_t watchdog_trips = 0;  ///< scans whose program time exceeded the watchdog
  Duration max_lateness{};           ///< worst (reached - deadline) from clock.wait_until
};

class CyclicTask {
 public:
  static constexpr const char* kWatchdogAlarm = "SCAN_WATCHDOG";
  static constexpr const char* kHalFaultAlarm = "HAL_FAULT";
  static constexpr const char* kProgramFaultAlarm = "PROGRAM_FAULT";

  /// Throws ConfigError when period or watchdog is not > 0.
  CyclicTask(TaskConfig cfg, hal::Clock& clock, IoBinding& io, Program& program,
             AlarmList& alarms, ExecutionMeter& meter);

  /// One scan, see the file comment. An exception from the program puts the outputs safe
  /// (alarm PROGRAM_FAULT, safe write of this scan) and is then rethrown.
  void scan();
  void run_scans(std::uint64_t n);
  /// Scans until stop() is true (checked before each scan) or `max_time` of clock time has
  /// passed since the call. Returns true when stop() ended it.
  bool run_until(const std::function<bool()>& stop, Duration max_time);

  Duration now() const { return clock_.now(); }
  const ScanStats& stats() const { return stats_; }
  const TaskConfig& config() const { return cfg_; }
  /// Time the next scan is due (absolute).
  Duration next_deadline() const;
  /// The task itself went safe (watchdog, HAL fault, exception) and was not reset yet.
  bool faulted() const { return faulted_; }

  /// Operator fault reset: resets the backend if it is in error (deactivate + activate),
  /// clears HAL_FAULT when the backend is healthy again, clears SCAN_WATCHDOG and
  /// PROGRAM_FAULT (events), acknowledges all alarms. Leaves the safe state only when no
  /// alarm is active afterwards (the program's included); returns whether it did.
  bool fault_reset();

 private:
  void go_safe(Duration now);
  void check_backend(Duration now);

  TaskConfig cfg_;
  hal::Clock& clock_;
  IoBinding& io_;
  Program& program_;
  AlarmList& alarms_;
  ExecutionMeter& meter_;
  ScanStats stats_;
  bool started_ = false;
  Duration start_{};
  bool faulted_ = false;
};

}  // namespace rowfeed::firmware
