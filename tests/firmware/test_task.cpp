#include <catch2/catch.hpp>

#include <stdexcept>

#include "fakes.hpp"
#include "firmware/task.hpp"
#include "common/config_error.hpp"

using namespace rowfeed;
using namespace rowfeed::firmware;
using namespace std::chrono_literals;
using test::FakeBackend;
using test::FakeClock;

namespace {

// Runs the rod and the drives every scan; a hook lets a test act inside a given scan.
class TestProgram final : public Program {
 public:
  explicit TestProgram(ProcessImage& img)
      : rod_(img.bit("Q_ROD_EXTEND")), drives_(img.bit("Q_DRIVES_ENABLE")) {}
  void update(Duration now, Duration period) override {
    nows.push_back(now);
    last_period = period;
    rod_ = true;
    drives_ = true;
    if (hook) hook(nows.size() - 1);
  }
  void on_fault(Duration now) override {
    ++faults;
    fault_at = now;
  }
  std::vector<Duration> nows;
  Duration last_period{};
  std::function<void(std::size_t scan)> hook;
  int faults = 0;
  Duration fault_at{-1};

 private:
  BitRef rod_, drives_;
};

struct Rig {
  hal::SymbolTable table = test::test_symbols();
  FakeBackend backend;
  FakeClock clock;
  AlarmList alarms;
  FixedCostMeter meter;  // 20 us per scan
  ProcessImage img{table};
  std::unique_ptr<IoBinding> io;
  TestProgram program{img};
  std::unique_ptr<CyclicTask> task;

  explicit Rig(TaskConfig cfg = {}) {
    backend.populate(table, {"horizontal"});
    io = std::make_unique<IoBinding>(backend, img, std::vector<std::string>{"horizontal"});
    task = std::make_unique<CyclicTask>(cfg, clock, *io, program, alarms, meter);
  }
  bool sent(std::size_t scan, const char* name) const { return backend.sent.at(scan).digital.at(name); }
};

}  // namespace

TEST_CASE("task: absolute deadlines, 1000 scans of 1 ms end at exactly 1 s", "[task]") {
  Rig rig;
  rig.task->run_scans(1000);
  CHECK(rig.clock.now() == 1s);
  CHECK(rig.task->now() == 1s);
  CHECK(rig.task->stats().scans == 1000);
  CHECK(rig.program.nows.size() == 1000);
  CHECK(rig.program.nows[0] == 0ms);
  CHECK(rig.program.nows[999] == 999ms);
  CHECK(rig.program.last_period == 1ms);
  CHECK(rig.backend.reads == 1000);
  CHECK(rig.backend.writes == 1000);
  CHECK(rig.task->stats().last_exec == 20us);
  CHECK(rig.task->stats().overruns == 0);
  CHECK_FALSE(rig.io->in_safe_state());
  CHECK(rig.sent(999, "Q_ROD_EXTEND"));
}

TEST_CASE("task: lateness does not accumulate", "[task]") {
  // A clock that wakes 300 us late every time, started at an odd time.
  TaskConfig cfg;
  cfg.period = 2ms;
  Rig rig(cfg);
  rig.clock.set(Duration{5'000'123});
  rig.clock.lateness = 300us;
  rig.task->run_scans(500);
  // Deadlines are start + n * period: the end is one lateness past the last one, not 500.
  CHECK(rig.clock.now() == Duration{5'000'123} + 500 * 2ms + 300us);
  CHECK(rig.task->stats().max_lateness == 300us);
  CHECK(rig.program.nows[1] == Duration{5'000'123} + 2ms + 300us);
}

TEST_CASE("task: watchdog trip puts the outputs safe in the same scan's write", "[task][watchdog]") {
  Rig rig;
  rig.program.hook = [&](std::size_t scan) {
    if (scan == 5) rig.meter.add_once(200ms);  // exceeds the 150 ms default watchdog
  };
  rig.task->run_scans(5);
  CHECK(rig.sent(4, "Q_ROD_EXTEND"));
  CHECK_FALSE(rig.sent(4, "Q_LAMP_FAULT"));

  rig.task->scan();  // scan 5 overruns
  CHECK(rig.alarms.is_active(CyclicTask::kWatchdogAlarm));
  CHECK(rig.io->in_safe_state());
  CHECK_FALSE(rig.sent(5, "Q_ROD_EXTEND"));   // the program had set it
  CHECK_FALSE(rig.sent(5, "Q_DRIVES_ENABLE"));
  CHECK(rig.sent(5, "Q_LAMP_FAULT"));          // safe value ON
  CHECK(rig.backend.axes["horizontal"]->log == std::vector<std::string>{"stop"});
  CHECK(rig.program.faults == 1);
  CHECK(rig.program.fault_at == 5ms);
  CHECK(rig.task->stats().watchdog_trips == 1);
  CHECK(rig.task->stats().overruns == 1);
  CHECK(rig.task->stats().max_exec == 200ms + 20us);
  CHECK(rig.clock.now() == 6ms);  // simulated time does not stretch

  // Latched: the program keeps running but the outputs stay safe.
  rig.task->run_scans(3);
  CHECK(rig.program.nows.size() == 9);
  CHECK_FALSE(rig.sent(8, "Q_ROD_EXTEND"));
  CHECK(rig.program.faults == 1);

  CHECK(rig.task->fault_reset());
  CHECK_FALSE(rig.io->in_safe_state());
  CHECK(rig.alarms.list().empty());
  rig.task->scan();
  CHECK(rig.sent(9, "Q_ROD_EXTEND"));
  CHECK_FALSE(rig.sent(9, "Q_LAMP_FAULT"));
}

TEST_CASE("task: an overrun within the watchdog is only counted", "[task][watchdog]") {
  Rig rig;
  rig.program.hook = [&](std::size_t scan) {
    if (scan == 2) rig.meter.add_once(3ms);
  };
  rig.task->run_scans(4);
  CHECK(rig.task->stats().overruns == 1);
  CHECK(rig.task->stats().watchdog_trips == 0);
  CHECK(rig.alarms.list().empty());
  CHECK_FALSE(rig.io->in_safe_state());
}

TEST_CASE("task: a custom watchdog", "[task][watchdog]") {
  TaskConfig cfg;
  cfg.period = 1ms;
  cfg.watchdog = 1500us;
  Rig rig(cfg);
  rig.program.hook = [&](std::size_t scan) {
    if (scan == 1) rig.meter.add_once(1480us);  // 1.5 ms total: not more than the watchdog
    if (scan == 2) rig.meter.add_once(1481us);
  };
  rig.task->run_scans(2);
  CHECK_FALSE(rig.io->in_safe_state());
  rig.task->scan();
  CHECK(rig.io->in_safe_state());
  CHECK(rig.task->stats().overruns == 2);
}

TEST_CASE("task: a HAL fault raises HAL_FAULT and goes safe", "[task][hal]") {
  Rig rig;
  rig.backend.on_read = [&](Duration now) {
    if (now == 3ms) rig.backend.fail(hal::ErrorKind::timeout, "remote I/O: inputs 40 ms old");
  };
  rig.task->run_scans(3);
  CHECK_FALSE(rig.io->in_safe_state());
  rig.task->scan();
  REQUIRE(rig.alarms.is_active(CyclicTask::kHalFaultAlarm));
  CHECK(rig.alarms.first_active()->text == "remote I/O: inputs 40 ms old");
  CHECK(rig.alarms.first_active()->raised_at == 3ms);
  CHECK(rig.io->in_safe_state());
  CHECK_FALSE(rig.sent(3, "Q_ROD_EXTEND"));
  CHECK(rig.sent(3, "Q_LAMP_FAULT"));
  CHECK(rig.program.faults == 1);

  rig.task->run_scans(2);
  CHECK(rig.program.faults == 1);

  SECTION("a reset that cannot revive the backend leaves the task safe") {
    rig.backend.stays_broken = true;
    CHECK_FALSE(rig.task->fault_reset());
    CHECK(rig.backend.deactivations == 1);
    CHECK(rig.io->in_safe_state());
    CHECK(rig.alarms.is_active(CyclicTask::kHalFaultAlarm));
    CHECK(rig.alarms.first_active()->acknowledged);
  }
  SECTION("a reset with the link back: deactivate, activate, run again") {
    CHECK(rig.task->fault_reset());
    CHECK(rig.backend.deactivations == 1);
    CHECK(rig.backend.activations == 1);
    CHECK_FALSE(rig.io->in_safe_state());
    CHECK(rig.alarms.list().empty());
    rig.task->scan();
    CHECK(rig.sent(6, "Q_ROD_EXTEND"));
  }
}

TEST_CASE("task: a failing write is caught in the same scan", "[task][hal]") {
  Rig rig;
  rig.backend.on_write = [&](Duration now) {
    if (now == 1ms) rig.backend.fail(hal::ErrorKind::connection, {});
  };
  rig.task->scan();
  rig.task->scan();
  CHECK(rig.io->in_safe_state());  // before the next scan's read
  REQUIRE(rig.alarms.is_active(CyclicTask::kHalFaultAlarm));
  CHECK(rig.alarms.first_active()->raised_at == 1ms);
  CHECK_THAT(rig.alarms.first_active()->text, Catch::Contains("connection"));
  CHECK(rig.sent(1, "Q_ROD_EXTEND"));  // that write had already gone out
  rig.task->scan();
  CHECK_FALSE(rig.sent(2, "Q_ROD_EXTEND"));
}

TEST_CASE("task: a program exception puts the outputs safe, then propagates", "[task]") {
  Rig rig;
  rig.program.hook = [&](std::size_t scan) {
    if (scan == 2) throw std::runtime_error("division by zero");
  };
  rig.task->run_scans(2);
  CHECK_THROWS_WITH(rig.task->scan(), "division by zero");
  CHECK(rig.io->in_safe_state());
  CHECK(rig.alarms.is_active(CyclicTask::kProgramFaultAlarm));
  CHECK_FALSE(rig.sent(2, "Q_ROD_EXTEND"));
  CHECK(rig.program.faults == 1);
  // A program alarm still active blocks the fault reset; once cleared it succeeds.
  rig.alarms.raise("ESTOP", "E-stop pressed", 3ms);
  CHECK_FALSE(rig.task->fault_reset());
  CHECK(rig.io->in_safe_state());
  rig.alarms.clear("ESTOP");
  CHECK(rig.task->fault_reset());
  CHECK_FALSE(rig.io->in_safe_state());
}

TEST_CASE("task: run_until stops on its condition or at max_time", "[task]") {
  Rig rig;
  CHECK(rig.task->run_until([&] { return rig.program.nows.size() == 7; }, 1s));
  CHECK(rig.clock.now() == 7ms);
  CHECK_FALSE(rig.task->run_until([] { return false; }, 50ms));
  CHECK(rig.clock.now() == 57ms);
  CHECK(rig.task->stats().scans == 57);
}

TEST_CASE("task: configuration is checked", "[task]") {
  TaskConfig cfg;
  cfg.period = 0ms;
  CHECK_THROWS_AS(Rig(cfg), rowfeed::ConfigError);
  cfg.period = 1ms;
  cfg.watchdog = 0ms;
  CHECK_THROWS_AS(Rig(cfg), rowfeed::ConfigError);
  CHECK(TaskConfig{}.watchdog == 150ms);
}
