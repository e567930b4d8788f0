#include "firmware/task.hpp"

#include <algorithm>

#include "common/config_error.hpp"

namespace rowfeed::firmware {

CyclicTask::CyclicTask(TaskConfig cfg, hal::Clock& clock, IoBinding& io, Program& program,
                       AlarmList& alarms, ExecutionMeter& meter)
    : cfg_(cfg), clock_(clock), io_(io), program_(program), alarms_(alarms), meter_(meter) {
  if (cfg_.period <= Duration::zero()) throw rowfeed::ConfigError("task: period must be > 0");
  if (cfg_.watchdog <= Duration::zero()) throw rowfeed::ConfigError("task: watchdog must be > 0");
}

Duration CyclicTask::next_deadline() const {
  if (!started_) return clock_.now();
  return start_ + static_cast<Duration::rep>(stats_.scans) * cfg_.period;
}

void CyclicTask::go_safe(Duration now) {
  io_.enter_safe_state();
  if (!faulted_) {
    faulted_ = true;
    program_.on_fault(now);
  }
}

void CyclicTask::check_backend(Duration now) {
  const hal::Status st = io_.backend_status();
  if (st.ok()) return;
  std::string text = st.message;
  if (text.empty()) text = std::string("backend ") + hal::to_string(st.state) + ": " + hal::to_string(st.error);
  alarms_.raise(kHalFaultAlarm, std::move(text), now);
  go_safe(now);
}

void CyclicTask::scan() {
  const Duration now = clock_.now();
  if (!started_) {
    started_ = true;
    start_ = now;
  }
  io_.read(now, cfg_.period);
  check_backend(now);

  meter_.start();
  try {
    program_.update(now, cfg_.period);
  } catch (const std::exception& e) {
    meter_.stop();
    alarms_.raise(kProgramFaultAlarm, std::string("program: ") + e.what(), now);
    go_safe(now);
    io_.write(now, cfg_.period);
    ++stats_.scans;
    throw;
  }
  const Duration exec = meter_.stop();

  ++stats_.scans;
  stats_.last_exec = exec;
  stats_.max_exec = std::max(stats_.max_exec, exec);
  if (exec > cfg_.period) ++stats_.overruns;
  if (exec > cfg_.watchdog) {
    ++stats_.watchdog_trips;
    alarms_.raise(kWatchdogAlarm,
                  "scan took " + std::to_string(exec.count() / 1000) + " us, watchdog " +
                      std::to_string(cfg_.watchdog.count() / 1000) + " us",
                  now);
    go_safe(now);
  }

  io_.write(now, cfg_.period);
  check_backend(now);

  const Duration deadline = start_ + static_cast<Duration::rep>(stats_.scans) * cfg_.period;
  const Duration reached = clock_.wait_until(deadline);
  stats_.max_lateness = std::max(stats_.max_lateness, reached - deadline);
}

void CyclicTask::run_scans(std::uint64_t n) {
  for (std::uint64_t i = 0; i < n; ++i) scan();
}

bool CyclicTask::run_until(const std::function<bool()>& stop, Duration max_time) {
  const Duration end = clock_.now() + max_time;
  while (true) {
    if (stop()) return true;
    if (clock_.now() >= end) return false;
    scan();
  }
}

bool CyclicTask::fault_reset() {
  if (!io_.backend_status().ok()) io_.reset_backend();
  if (io_.backend_status().ok()) alarms_.clear(kHalFaultAlarm);
  alarms_.clear(kWatchdogAlarm);
  alarms_.clear(kProgramFaultAlarm);
  alarms_.acknowledge_all();
  if (alarms_.any_active()) return false;
  io_.leave_safe_state();
  faulted_ = false;
  return true;
}

}  // namespace rowfeed::firmware
