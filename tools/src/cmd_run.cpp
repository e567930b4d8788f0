// `rowfeed run`: the firmware against a backend (sim or Modbus TCP), on the simulated clock
// or paced to wall time (--realtime), running the homing or the feeder program.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <thread>

#include "app.hpp"
#include "commands.hpp"
#include "hal/modbus_tcp/modbus_backend.hpp"
#include "hal/realtime/asio_clock.hpp"
#include "plant/machine.hpp"
#include "plant_server.hpp"
#include "realtime_meter.hpp"
#include "scoring.hpp"
#include "sequences/feeder.hpp"
#include "sequences/homing.hpp"
#include "sequences/recipe.hpp"

namespace rowfeed::tools {

namespace {

struct RunOptions {
  CommonOptions common;
  std::string hal = "sim";
  std::string program = "homing";
  SimRig::Options rig;
  double max_time_s = 60.0;
  bool list_faults = false;
  std::string endpoint = "127.0.0.1:1502";
  std::string io_map;
  bool realtime = false;
  bool lockstep = false;
  std::uint64_t cycles = 0;
  std::string score_out;
  double connect_timeout_s = 5.0;
  bool keep_running = false;
  int spin_us = 0;
  int rt_priority = 0;
};

// What a run needs whichever the backend; members refer to earlier ones.
struct Rig {
  std::optional<SimRig> sim;
  hal::SymbolTable symbols;
  std::unique_ptr<hal::modbus_tcp::ModbusBackend> modbus;
  hal::Backend* backend = nullptr;
  std::unique_ptr<firmware::ProcessImage> own_image;
  std::unique_ptr<firmware::IoBinding> own_io;
  firmware::AlarmList own_alarms;
  hal::sim::SimClock sim_clock;
  std::unique_ptr<hal::realtime::AsioClock> rt_clock;
  firmware::FixedCostMeter fixed_meter;
  SteadyMeter steady_meter;
  std::unique_ptr<Scoring> scoring;

  firmware::ProcessImage& image() { return sim ? *sim->image : *own_image; }
  firmware::IoBinding& io() { return sim ? *sim->io : *own_io; }
  firmware::AlarmList& alarms() { return sim ? sim->alarms : own_alarms; }
  hal::Clock& clock() {
    if (rt_clock) return *rt_clock;
    return sim ? static_cast<hal::Clock&>(sim->clock) : sim_clock;
  }
  firmware::ExecutionMeter& meter() {
    if (rt_clock) return steady_meter;
    return sim ? static_cast<firmware::ExecutionMeter&>(sim->meter) : fixed_meter;
  }

  explicit Rig(const RunOptions& o) {
    if (o.realtime) {
      hal::realtime::WaitOptions w;
      w.spin = std::chrono::microseconds(o.spin_us);
      rt_clock = std::make_unique<hal::realtime::AsioClock>(w);
      if (o.rt_priority > 0) std::printf("realtime: %s\n", request_realtime(o.rt_priority).note.c_str());
    }
    if (o.hal == "sim") {
      sim.emplace(o.common, o.rig);
      backend = sim->backend.get();
      if (o.program == "feeder") scoring = std::make_unique<Scoring>(o.common, o.rig.seed, *sim->backend);
      return;
    }
    symbols = hal::SymbolTable::load(config_file(o.common, "symbols.json"));
    const std::string map_path = o.io_map.empty() ? config_file(o.common, "io_map.json") : o.io_map;
    modbus = std::make_unique<hal::modbus_tcp::ModbusBackend>(
        symbols, hal::modbus_tcp::IoMap::load(map_path), hal::modbus_tcp::Endpoint::parse(o.endpoint),
        o.lockstep, map_path);
    if (auto s = modbus->init(); s.error == hal::ErrorKind::config) throw rowfeed::ConfigError(s.message);
    // The server may still be starting: retry the first connection for a while.
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.connect_timeout_s);
    hal::Status s = modbus->activate();
    while (!s.ok() && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      modbus->deactivate();
      s = modbus->activate();
    }
    if (!s.ok()) throw std::runtime_error("modbus backend: " + s.message);
    backend = modbus.get();
    own_image = std::make_unique<firmware::ProcessImage>(symbols);
    own_io = std::make_unique<firmware::IoBinding>(*backend, *own_image, feeder_axes());
  }
};

int report_alarm(Rig& rig) {
  if (auto a = rig.alarms().first_active()) {
    std::printf("ALARM %s: %s (at %.3f s)\n", a->name.c_str(), a->text.c_str(), hal::to_seconds(a->raised_at));
    std::fprintf(stderr, "rowfeed: alarm %s\n", a->name.c_str());
    return 3;
  }
  return 0;
}

void report_task(Rig& rig, const firmware::CyclicTask& task, const RunOptions& o) {
  const auto& st = task.stats();
  std::printf("%s time %.3f s, %llu scans, %llu overruns, max exec %.3f ms, max lateness %.3f ms\n",
              o.realtime ? "wall" : "simulated", hal::to_seconds(task.now()),
              static_cast<unsigned long long>(st.scans), static_cast<unsigned long long>(st.overruns),
              hal::to_seconds(st.max_exec) * 1e3, hal::to_seconds(st.max_lateness) * 1e3);
  if (rig.modbus) {
    const auto& l = rig.modbus->stats();
    std::printf("modbus %s: %llu requests, %llu exchanges, %llu failures, %llu exceptions, %llu connects, "
                "at most %llu axis calls waiting\n",
                o.endpoint.c_str(), static_cast<unsigned long long>(l.requests),
                static_cast<unsigned long long>(l.exchanges), static_cast<unsigned long long>(l.failures),
                static_cast<unsigned long long>(l.exceptions), static_cast<unsigned long long>(l.connects),
                static_cast<unsigned long long>(l.max_axis_queue));
  }
}

bool scans_done(const firmware::CyclicTask& task, const RunOptions& o) {
  return o.cycles > 0 && task.stats().scans >= o.cycles;
}

int run_homing(const RunOptions& o) {
  Rig rig(o);
  sequences::HomingProgram program(sequences::HomingPlan::feeder_default(), rig.image(), rig.io(), rig.alarms());
  firmware::CyclicTask task(firmware::TaskConfig{}, rig.clock(), rig.io(), program, rig.alarms(), rig.meter());
  task.run_until([&] { return program.homed() || rig.alarms().any_active() || scans_done(task, o); },
                 hal::from_seconds(o.max_time_s));
  // Two more scans: the last reference point is written, then read back into the status.
  if (program.homed()) task.run_scans(2);

  std::printf("homing on the %s machine, %d-cell tray, seed %llu\n", o.hal == "sim" ? "simulated" : o.endpoint.c_str(),
              o.rig.tray_cells, static_cast<unsigned long long>(o.rig.seed));
  std::printf("%-11s %10s %10s %10s %9s\n", "part", "cmd_mm", "real_mm", "took_s", "state");
  for (const auto& r : program.records()) {
    double real = 0.0, cmd = 0.0;
    if (rig.sim) {
      const auto& st = rig.sim->backend->state();
      real = r.name == "horizontal" ? st.horizontal.position_mm
             : r.name == "vertical" ? st.vertical.position_mm
             : r.name == "spread"   ? st.spread.position_mm
                                    : st.rod.rod_mm;
    }
    cmd = r.name == "rod" ? real : rig.io().axis(r.name).status().commanded_position_mm;
    const double took = r.done ? hal::to_seconds(r.finished - r.started) : 0.0;
    std::printf("%-11s %10.3f %10.3f %10.3f %9s\n", r.name.c_str(), cmd, real, took, r.done ? "homed" : "NOT HOMED");
  }
  report_task(rig, task, o);
  if (int rc = report_alarm(rig)) return rc;
  if (!program.homed() && !scans_done(task, o)) {
    std::fprintf(stderr, "rowfeed: homing did not finish within %.1f s\n", o.max_time_s);
    return 4;
  }
  return 0;
}

// --keep-running: scan on after an alarm, in the safe state, as a PLC does, until the tray is
// done or --max-time. The fault reset button (I_RESET) resets the fault, the HAL included
// (backend deactivate + activate); the machine then waits in IDLE for I_START. Events are
// printed as they happen (t = clock seconds), for an operator or a test to follow.
void run_supervised(Rig& rig, firmware::CyclicTask& task, sequences::FeederProgram& program, const RunOptions& o) {
  firmware::BitRef reset_button = rig.image().bit("I_RESET");
  const hal::Duration end = task.now() + hal::from_seconds(o.max_time_s);
  bool link = rig.modbus ? rig.modbus->connected() : true;
  bool running = false, reset_was = false;
  std::string alarm;
  auto event = [&](const std::string& text) {
    std::printf("t=%.3f s: %s\n", hal::to_seconds(task.now()), text.c_str());
    std::fflush(stdout);
  };
  while (!program.finished() && task.now() < end && !scans_done(task, o)) {
    task.scan();
    const auto first = rig.alarms().first_active();
    if (first && first->name != alarm) event("ALARM " + first->name + ": " + first->text + "; outputs safe");
    alarm = first ? first->name : std::string();
    if (rig.modbus && rig.modbus->connected() != link) {
      link = !link;
      const hal::Status st = rig.modbus->status();
      event(std::string("link ") + (link ? "up" : "down") + " (connects " + std::to_string(rig.modbus->stats().connects) +
            "), backend " + hal::to_string(st.state) +
            (link && !st.ok() ? ": the machine stays stopped until a fault reset (I_RESET)" : ""));
    }
    const bool reset = reset_button.get();
    if (reset && !reset_was) {
      program.fault_reset();
      if (task.faulted()) {
        const bool ok = task.fault_reset();
        const auto left = rig.alarms().first_active();
        event(ok ? std::string("fault reset: backend ") + hal::to_string(rig.io().backend_status().state) +
                       ", alarms cleared; waiting for I_START"
                 : "fault reset refused: " + (left ? left->name + ": " + left->text : std::string("backend not ok")));
      }
    }
    reset_was = reset;
    if (program.running() != running) {
      running = !running;
      event(running ? "running" : "stopped");
    }
  }
}

int run_feeder(const RunOptions& o) {
  Rig rig(o);
  sequences::Recipe recipe = sequences::Recipe::for_tray(o.common.config_dir, o.rig.tray_cells);
  sequences::FeederProgram program(recipe, rig.image(), rig.io(), rig.alarms(), o.rig.trays);
  firmware::CyclicTask task(firmware::TaskConfig{}, rig.clock(), rig.io(), program, rig.alarms(), rig.meter());
  program.start();
  if (o.keep_running)
    run_supervised(rig, task, program, o);
  else
    task.run_until([&] { return program.finished() || rig.alarms().any_active() || scans_done(task, o); },
                   hal::from_seconds(o.max_time_s));

  std::printf("feeder on the %s machine, %d-cell tray x%d, seed %llu: %d rows, %d late, %s\n",
              o.hal == "sim" ? "simulated" : o.endpoint.c_str(), o.rig.tray_cells, o.rig.trays,
              static_cast<unsigned long long>(o.rig.seed), program.counters().rows, program.counters().late_cycles,
              program.finished() ? "finished" : "NOT finished");
  if (rig.scoring) {
    const auto j = rig.scoring->to_json();
    std::printf("score %s\n", j["score"].dump().c_str());
    if (!o.score_out.empty()) std::ofstream(o.score_out) << j.dump(1) << "\n";
  }
  report_task(rig, task, o);
  if (int rc = report_alarm(rig)) return rc;
  if (!program.finished() && !scans_done(task, o)) {
    std::fprintf(stderr, "rowfeed: the feeder did not finish within %.1f s\n", o.max_time_s);
    return 4;
  }
  return 0;
}

}  // namespace

void register_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand("run", "run a firmware program against a HAL backend");
  add_common_options(*cmd, o->common);
  cmd->add_option("--hal", o->hal, "backend: sim or modbus")->check(CLI::IsMember({"sim", "modbus"}))->capture_default_str();
  cmd->add_option("--program", o->program, "program: homing or feeder")
      ->check(CLI::IsMember({"homing", "feeder"}))
      ->capture_default_str();
  cmd->add_option("--endpoint", o->endpoint, "modbus: the server's HOST:PORT")->capture_default_str();
  cmd->add_option("--io-map", o->io_map, "modbus: I/O map JSON (default: config/io_map.json)");
  cmd->add_flag("--lockstep", o->lockstep, "modbus: step the server's plant once per scan (deterministic)");
  cmd->add_flag("--realtime", o->realtime, "pace the scan to wall time (Asio steady_timer)");
  cmd->add_option("--spin-us", o->spin_us, "realtime: poll the clock for the last N us before each deadline")
      ->check(CLI::Range(0, 5000))
      ->capture_default_str();
  cmd->add_option("--rt-priority", o->rt_priority, "realtime: ask for SCHED_FIFO at this priority (0: normal)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  cmd->add_option("--cycles", o->cycles, "stop after this many scans (0: no limit)")->capture_default_str();
  cmd->add_option("--connect-timeout", o->connect_timeout_s, "modbus: seconds to wait for the server at start")
      ->capture_default_str();
  cmd->add_option("--tray", o->rig.tray_cells, "tray type: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  cmd->add_option("--trays", o->rig.trays, "feeder: trays to run")->check(CLI::Range(1, 100))->capture_default_str();
  cmd->add_option("--seed", o->rig.seed, "seed of the run's one random generator")->capture_default_str();
  cmd->add_option("--fault", o->rig.faults, "inject a plant fault NAME:KIND[@SECONDS] (repeatable)");
  cmd->add_option("--score-out", o->score_out, "sim feeder: write the seedling score JSON here");
  cmd->add_flag("--list-faults", o->list_faults, "print every fault NAME and KIND and exit");
  cmd->add_flag("--keep-running", o->keep_running,
                "feeder: after an alarm, scan on in the safe state until --max-time; I_RESET resets the fault "
                "(HAL included), I_START starts again");
  cmd->add_option("--max-time", o->max_time_s, "clock seconds before giving up")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    std::signal(SIGPIPE, SIG_IGN);
    if (o->list_faults) {
      for (const auto& [name, kind] : plant::Machine::list_faults()) std::printf("%s:%s\n", name.c_str(), kind.c_str());
      return;
    }
    if (o->keep_running && o->program != "feeder")
      throw rowfeed::ConfigError("--keep-running: only with --program feeder");
    if (o->hal == "modbus" && !o->rig.faults.empty())
      throw rowfeed::ConfigError("--fault: plant faults are injected on the plant-server, not over Modbus");
    const int rc = o->program == "feeder" ? run_feeder(*o) : run_homing(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace rowfeed::tools
