// `rowfeed run`: the firmware against a backend (sim or Modbus TCP), on the simulated clock
// or paced to wall time (--realtime), running the homing or the feeder program.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <thread>

#include "tools/cli/app.hpp"
#include "tools/reports/atomic_file.hpp"
#include "tools/cli/commands.hpp"
#include "hal/modbus_tcp/modbus_backend.hpp"
#include "hal/realtime/asio_clock.hpp"
#include "plant/machine.hpp"
#include "tools/plant_server/plant_server.hpp"
#include "realtime_meter.hpp"
#include "rig/production.hpp"
#include "tools/reports/scoring.hpp"
#include "sequences/feeder.hpp"
#include "sequences/homing.hpp"
#include "sequences/recipe.hpp"

namespace rowfeed::tools {

namespace {

struct RunOptions {
  CommonOptions common;
  rig::BackendChoice backend;
  std::string program = "homing";
  rig::WorldChoice world;
  double max_time_s = 60.0;
  bool list_faults = false;
  bool realtime = false;
  std::uint64_t cycles = 0;
  std::string score_out;
  bool keep_running = false;
  int spin_us = 0;
  int rt_priority = 0;
  std::string retain;  ///< production log and retained data (feeder)
  bool cold = false;
  std::string crash_at;
  std::string recipe_file;
};

// The rig, paced to wall time with --realtime; members refer to earlier ones.
struct Run {
  rig::Rig rig;
  std::unique_ptr<hal::realtime::AsioClock> rt_clock;
  SteadyMeter steady_meter;

  Run(const rig::ConfigFolder& config, const RunOptions& o) : rig(config, o.world, o.backend) {
    if (!o.realtime) return;
    hal::realtime::WaitOptions w;
    w.spin = std::chrono::microseconds(o.spin_us);
    rt_clock = std::make_unique<hal::realtime::AsioClock>(w);
    if (o.rt_priority > 0) std::printf("realtime: %s\n", request_realtime(o.rt_priority).note.c_str());
    rig.use_clock(*rt_clock, steady_meter);
  }
};

int report_alarm(rig::Rig& rig) {
  if (auto a = rig.alarms().first_active()) {
    std::printf("ALARM %s: %s (at %.3f s)\n", a->name.c_str(), a->text.c_str(), hal::to_seconds(a->raised_at));
    std::fprintf(stderr, "rowfeed: alarm %s\n", a->name.c_str());
    return 3;
  }
  return 0;
}

void report_task(rig::Rig& rig, const firmware::CyclicTask& task, const RunOptions& o) {
  const auto& st = task.stats();
  std::printf("%s time %.3f s, %llu scans, %llu overruns, max exec %.3f ms, max lateness %.3f ms\n",
              o.realtime ? "wall" : "simulated", hal::to_seconds(task.now()),
              static_cast<unsigned long long>(st.scans), static_cast<unsigned long long>(st.overruns),
              hal::to_seconds(st.max_exec) * 1e3, hal::to_seconds(st.max_lateness) * 1e3);
  if (rig.modbus()) {
    const auto& l = rig.modbus()->stats();
    std::printf("modbus %s: %llu requests, %llu exchanges, %llu failures, %llu exceptions, %llu connects, "
                "at most %llu axis calls waiting\n",
                o.backend.endpoint.c_str(), static_cast<unsigned long long>(l.requests),
                static_cast<unsigned long long>(l.exchanges), static_cast<unsigned long long>(l.failures),
                static_cast<unsigned long long>(l.exceptions), static_cast<unsigned long long>(l.connects),
                static_cast<unsigned long long>(l.max_axis_queue));
  }
}

bool scans_done(const firmware::CyclicTask& task, const RunOptions& o) {
  return o.cycles > 0 && task.stats().scans >= o.cycles;
}

int run_homing(const RunOptions& o) {
  const rig::ConfigFolder config = config_folder(o.common);
  Run run(config, o);
  rig::Rig& rig = run.rig;
  sequences::HomingProgram program(sequences::HomingPlan::feeder_default(), rig.image(), rig.io(), rig.alarms());
  firmware::CyclicTask task = rig.make_task(program);
  task.run_until([&] { return program.homed() || rig.alarms().any_active() || scans_done(task, o); },
                 hal::from_seconds(o.max_time_s));
  // Two more scans: the last reference point is written, then read back into the status.
  if (program.homed()) task.run_scans(2);

  std::printf("homing on the %s machine, %d-cell tray, seed %llu\n",
              rig.sim() ? "simulated" : o.backend.endpoint.c_str(), o.world.tray_cells,
              static_cast<unsigned long long>(o.world.seed));
  std::printf("%-11s %10s %10s %10s %9s\n", "part", "cmd_mm", "real_mm", "took_s", "state");
  for (const auto& r : program.records()) {
    double real = 0.0, cmd = 0.0;
    if (rig.sim()) {
      const auto& st = rig.sim()->state();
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
void run_supervised(rig::Rig& rig, firmware::CyclicTask& task, sequences::FeederProgram& program, const RunOptions& o) {
  firmware::BitRef reset_button = rig.image().bit("I_RESET");
  const hal::Duration end = task.now() + hal::from_seconds(o.max_time_s);
  bool link = rig.modbus() ? rig.modbus()->connected() : true;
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
    if (rig.modbus() && rig.modbus()->connected() != link) {
      link = !link;
      const hal::Status st = rig.modbus()->status();
      event(std::string("link ") + (link ? "up" : "down") + " (connects " + std::to_string(rig.modbus()->stats().connects) +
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
  const rig::ConfigFolder config = config_folder(o.common);
  Run run(config, o);
  rig::Rig& rig = run.rig;
  sequences::Recipe recipe = sequences::Recipe::for_tray(config.dir, o.world.tray_cells);
  sequences::FeederProgram program(recipe, rig.image(), rig.io(), rig.alarms(), o.world.trays);
  firmware::CyclicTask task = rig.make_task(program);
  program.start();
  if (o.keep_running)
    run_supervised(rig, task, program, o);
  else
    task.run_until([&] { return program.finished() || rig.alarms().any_active() || scans_done(task, o); },
                   hal::from_seconds(o.max_time_s));

  std::printf("feeder on the %s machine, %d-cell tray x%d, seed %llu: %d rows, %d late, %s\n",
              rig.sim() ? "simulated" : o.backend.endpoint.c_str(), o.world.tray_cells, o.world.trays,
              static_cast<unsigned long long>(o.world.seed), program.counters().rows, program.counters().late_cycles,
              program.finished() ? "finished" : "NOT finished");
  if (rig.world()) {
    const auto j = score_json(*rig.world());
    std::printf("score %s\n", j["score"].dump().c_str());
    if (!o.score_out.empty()) write_file_atomic(o.score_out, j.dump(1) + "\n");
  }
  report_task(rig, task, o);
  if (int rc = report_alarm(rig)) return rc;
  if (!program.finished() && !scans_done(task, o)) {
    std::fprintf(stderr, "rowfeed: the feeder did not finish within %.1f s\n", o.max_time_s);
    return 4;
  }
  return 0;
}

// --crash-at: the process kills itself (SIGKILL, no cleanup) at one moment, for crash tests.
//   STEP:SECONDS   SECONDS into the first visit of the feeder's step STEP in this process
//   TRAY_CHANGE:SECONDS   SECONDS into a tray change running in this process
//   commit:N       inside the N-th commit of this process, before its COMMIT
struct CrashPoint {
  std::string step;
  double seconds = 0;
  int commit = 0;
  hal::Duration change_began{-1};

  static CrashPoint parse(const std::string& spec) {
    const auto colon = spec.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
      throw ConfigError("--crash-at " + spec + ": expected STEP:SECONDS, TRAY_CHANGE:SECONDS or commit:N");
    CrashPoint c;
    const std::string head = spec.substr(0, colon), tail = spec.substr(colon + 1);
    char* end = nullptr;
    if (head == "commit") {
      const long n = std::strtol(tail.c_str(), &end, 10);
      if (*end != '\0' || n < 1 || n > 1000000) throw ConfigError("--crash-at " + spec + ": N must be 1..1000000");
      c.commit = static_cast<int>(n);
      return c;
    }
    c.step = head;
    c.seconds = std::strtod(tail.c_str(), &end);
    if (*end != '\0' || !(c.seconds >= 0.0 && c.seconds <= 1e6))
      throw ConfigError("--crash-at " + spec + ": SECONDS must be a number in [0, 1e6]");
    return c;
  }
  void check_step(const sequences::FeederProgram& p) const {
    if (step.empty() || step == "TRAY_CHANGE") return;
    std::string names;
    for (const auto& s : p.chain().steps()) {
      if (s.name == step) return;
      names += (names.empty() ? "" : ", ") + s.name;
    }
    throw ConfigError("--crash-at: '" + step + "' is not a step of the feeder (TRAY_CHANGE, " + names + ")");
  }
  void after_scan(hal::Duration now, const sequences::FeederProgram& p) {
    if (step == "TRAY_CHANGE") {
      if (!p.changing_tray()) {
        change_began = hal::Duration{-1};
        return;
      }
      if (change_began < hal::Duration{}) change_began = now;
      if (now - change_began >= hal::from_seconds(seconds)) die();
    } else if (!step.empty() && p.chain().active_name() == step && p.chain().elapsed() >= hal::from_seconds(seconds)) {
      die();
    }
  }
  static void die() {
    std::fflush(stdout);
    std::raise(SIGKILL);
  }
};

int run_production(const RunOptions& o) {
  const rig::ConfigFolder config = config_folder(o.common);
  rig::ProductionOptions p;
  p.log_path = o.retain;
  p.cold = o.cold;
  p.world = o.world;
  p.backend = o.backend;
  p.recipe_file = o.recipe_file;
  p.max_time_s = o.max_time_s;
  auto crash = std::make_shared<CrashPoint>();
  if (!o.crash_at.empty()) {
    *crash = CrashPoint::parse(o.crash_at);
    p.before_start = [crash](const sequences::FeederProgram& prog) { crash->check_step(prog); };
    p.after_scan = [crash](hal::Duration now, const sequences::FeederProgram& prog) { crash->after_scan(now, prog); };
    if (crash->commit > 0)
      p.inside_commit = [crash](int n) {
        if (n == crash->commit) CrashPoint::die();
      };
  }
  rig::ProductionResult r;
  try {
    r = rig::run_production(config, p);
  } catch (const rig::ProductionLogError& e) {
    if (e.kind() == rig::ProductionLogError::Kind::write_failed) throw WriteError(e.what());
    throw ConfigError(e.what());
  } catch (const firmware::RetainError& e) {
    throw ConfigError(o.retain + ": " + e.what() + "; it is left as it is (--cold starts anew)");
  }
  if (r.already_finished) {
    std::printf("production run, log %s: finished at controller start %d (%d rows done, %d interrupted, %d tray(s) "
                "done, simulated time %.3f s); nothing to continue, the file is left as it is (--cold starts anew)\n",
                o.retain.c_str(), r.segment, r.rows_done, r.rows_interrupted, r.trays_done, r.sim_s);
    return 0;
  }
  std::printf("production run, log %s: %s start %d", o.retain.c_str(), r.warm ? "warm" : "cold", r.segment);
  if (r.replayed_segments > 0)
    std::printf(" (the simulated machine replayed through %d controller start(s), %llu scans)", r.replayed_segments,
                static_cast<unsigned long long>(r.replayed_scans));
  std::printf("\nfeeder on the %s machine, %d-cell tray x%d, seed %llu: %d rows done, %d interrupted, %d tray(s) done, %s\n",
              o.backend.hal == "sim" ? "simulated" : o.backend.endpoint.c_str(), o.world.tray_cells, o.world.trays,
              static_cast<unsigned long long>(o.world.seed), r.rows_done, r.rows_interrupted, r.trays_done,
              r.finished ? "finished" : "NOT finished");
  std::printf("simulated time %.3f s, %d commits\n", r.sim_s, r.commits);
  if (r.alarm) {
    std::printf("ALARM %s\n", r.alarm->c_str());
    return 3;
  }
  if (!r.finished) {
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
  add_backend_options(*cmd, o->backend);
  cmd->add_option("--program", o->program, "program: homing or feeder")
      ->check(CLI::IsMember({"homing", "feeder"}))
      ->capture_default_str();
  cmd->add_flag("--realtime", o->realtime, "pace the scan to wall time (Asio steady_timer)");
  cmd->add_option("--spin-us", o->spin_us, "realtime: poll the clock for the last N us before each deadline")
      ->check(integer_in(0, 5000, "us"))
      ->capture_default_str();
  cmd->add_option("--rt-priority", o->rt_priority, "realtime: ask for SCHED_FIFO at this priority (0: normal)")
      ->check(integer_in(0, 99))
      ->capture_default_str();
  cmd->add_option("--cycles", o->cycles, "stop after this many scans (0: no limit)")
      ->check(integer_in(0, 1000000000000LL))
      ->capture_default_str();
  cmd->add_option("--tray", o->world.tray_cells, "tray type: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  cmd->add_option("--trays", o->world.trays, "feeder: trays to run")->check(integer_in(1, 100))->capture_default_str();
  cmd->add_option("--seed", o->world.seed, "seed of the run's one random generator")
      ->check(seed_value())
      ->capture_default_str();
  cmd->add_option("--fault", o->world.faults, "inject a plant fault NAME:KIND[@SECONDS] (repeatable)");
  cmd->add_option("--score-out", o->score_out, "sim feeder: write the seedling score JSON here");
  cmd->add_flag("--list-faults", o->list_faults, "print every fault NAME and KIND and exit");
  cmd->add_flag("--keep-running", o->keep_running,
                "feeder: after an alarm, scan on in the safe state until --max-time; I_RESET resets the fault "
                "(HAL included), I_START starts again");
  cmd->add_option("--retain", o->retain,
                  "feeder: keep retained data and the production log in this SQLite file; a file that holds a run "
                  "is continued (warm start)");
  cmd->add_flag("--cold", o->cold, "with --retain: start anew, clearing the file's retained data and log");
  cmd->add_option("--recipe", o->recipe_file, "with --retain, cold start: recipe JSON (default: config/recipes/tray<N>.json)");
  cmd->add_option("--crash-at", o->crash_at,
                  "with --retain, for crash tests: SIGKILL this process at STEP:SECONDS, TRAY_CHANGE:SECONDS or "
                  "commit:N");
  cmd->add_option("--max-time", o->max_time_s, "clock seconds before giving up")
      ->check(number_in(0.001, 1e6, "s"))
      ->capture_default_str();
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    std::signal(SIGPIPE, SIG_IGN);
    if (o->list_faults) {
      for (const auto& [name, kind] : plant::Machine::list_faults()) std::printf("%s:%s\n", name.c_str(), kind.c_str());
      return;
    }
    if (o->keep_running && o->program != "feeder")
      throw ConfigError("--keep-running: only with --program feeder");
    if (o->retain.empty()) {
      for (const auto& [given, name] : {std::pair{o->cold, "--cold"}, std::pair{!o->crash_at.empty(), "--crash-at"},
                                        std::pair{!o->recipe_file.empty(), "--recipe"}})
        if (given) throw ConfigError(std::string(name) + ": only with --retain FILE");
    } else {
      if (o->program != "feeder") throw ConfigError("--retain: only with --program feeder");
      for (const auto& [given, name] : {std::pair{o->keep_running, "--keep-running"}, std::pair{o->realtime, "--realtime"},
                                        std::pair{o->cycles > 0, "--cycles"}, std::pair{!o->score_out.empty(), "--score-out"}})
        if (given) throw ConfigError(std::string("--retain: not with ") + name);
      const int rc = run_production(*o);
      if (rc != 0) throw CLI::RuntimeError(rc);
      return;
    }
    const int rc = o->program == "feeder" ? run_feeder(*o) : run_homing(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace rowfeed::tools
