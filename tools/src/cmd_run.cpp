// `rowfeed run`: the firmware against a backend. Builds the rig, runs the chosen program on
// the simulated clock and reports.
#include <cstdio>
#include <stdexcept>

#include "app.hpp"
#include "commands.hpp"
#include "plant/machine.hpp"
#include "sequences/homing.hpp"

namespace rowfeed::tools {

namespace {

struct RunOptions {
  CommonOptions common;
  std::string hal = "sim";
  std::string program = "homing";
  SimRig::Options rig;
  double max_time_s = 60.0;
  bool list_faults = false;
};

int run_homing(const RunOptions& o) {
  SimRig rig(o.common, o.rig);
  sequences::HomingProgram program(sequences::HomingPlan::feeder_default(), *rig.image, *rig.io,
                                   rig.alarms);
  firmware::CyclicTask task(firmware::TaskConfig{}, rig.clock, *rig.io, program, rig.alarms,
                            rig.meter);
  task.run_until([&] { return program.homed() || rig.alarms.any_active(); },
                 hal::from_seconds(o.max_time_s));

  std::printf("homing on the simulated machine, %d-cell tray, seed %llu\n", o.rig.tray_cells,
              static_cast<unsigned long long>(o.rig.seed));
  std::printf("%-11s %10s %10s %10s %9s\n", "part", "cmd_mm", "real_mm", "took_s", "state");
  const auto& st = rig.backend->state();
  auto real_mm = [&](const std::string& name) {
    if (name == "horizontal") return st.horizontal.position_mm;
    if (name == "vertical") return st.vertical.position_mm;
    if (name == "spread") return st.spread.position_mm;
    return st.rod.rod_mm;
  };
  for (const auto& r : program.records()) {
    const double cmd = r.name == "rod" ? st.rod.rod_mm
                                       : rig.io->axis(r.name).status().commanded_position_mm;
    const double took = r.done ? hal::to_seconds(r.finished - r.started) : 0.0;
    std::printf("%-11s %10.3f %10.3f %10.3f %9s\n", r.name.c_str(), cmd, real_mm(r.name), took,
                r.done ? "homed" : "NOT HOMED");
  }
  std::printf("simulated time %.3f s, %llu scans\n", hal::to_seconds(task.now()),
              static_cast<unsigned long long>(task.stats().scans));
  if (auto a = rig.alarms.first_active()) {
    std::printf("ALARM %s: %s (at %.3f s)\n", a->name.c_str(), a->text.c_str(),
                hal::to_seconds(a->raised_at));
    std::fprintf(stderr, "rowfeed: alarm %s\n", a->name.c_str());
    return 3;
  }
  if (!program.homed()) {
    std::fprintf(stderr, "rowfeed: homing did not finish within %.1f s\n", o.max_time_s);
    return 4;
  }
  return 0;
}

}  // namespace

void register_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand("run", "run a firmware program against a HAL backend");
  add_common_options(*cmd, o->common);
  cmd->add_option("--hal", o->hal, "backend: sim")->check(CLI::IsMember({"sim"}))->capture_default_str();
  cmd->add_option("--program", o->program, "program: homing")
      ->check(CLI::IsMember({"homing"}))
      ->capture_default_str();
  cmd->add_option("--tray", o->rig.tray_cells, "tray type: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  cmd->add_option("--seed", o->rig.seed, "seed of the run's one random generator")->capture_default_str();
  cmd->add_option("--fault", o->rig.faults, "inject a plant fault NAME:KIND[@SECONDS] (repeatable)");
  cmd->add_flag("--list-faults", o->list_faults, "print every fault NAME and KIND and exit");
  cmd->add_option("--max-time", o->max_time_s, "simulated seconds before giving up")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    if (o->list_faults) {
      for (const auto& [name, kind] : plant::Machine::list_faults())
        std::printf("%s:%s\n", name.c_str(), kind.c_str());
      return;
    }
    const int rc = run_homing(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace rowfeed::tools
