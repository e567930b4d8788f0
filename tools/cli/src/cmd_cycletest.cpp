// `rowfeed cycletest`: the field trial of HU et al. 2022 (its Table 7) in simulation.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "progress_bar.hpp"
#include "tools/reports/atomic_file.hpp"
#include "tools/cli/app.hpp"
#include "tools/cli/commands.hpp"
#include "tools/reports/pick_record.hpp"
#include "rig/cycle_test.hpp"
#include "tools/reports/seed_study.hpp"
#include "tools/reports/trace_recorder.hpp"

namespace rowfeed::tools {

namespace {

struct Options {
  CommonOptions common;
  rig::CycleTestOptions test;
  std::vector<double> rates{16, 20, 24};
  std::string json_file;
  std::string picks_file;
  bool max_rate = false;
  int seeds = 1;
  bool progress = true;
};

nlohmann::json to_json(const rig::RateResult& r) {
  nlohmann::json j = {{"rate_per_min", r.rate_per_min},
                      {"cycle_s", std::round(r.cycle_s * 1e4) / 1e4},
                      {"achieved_rate_per_min", std::round(r.achieved_rate_per_min * 100) / 100},
                      {"cells", r.cells},
                      {"seedlings", r.seedlings},
                      {"pick_failures", r.pick_failures},
                      {"broken", r.broken},
                      {"drop_failures", r.drop_failures},
                      {"success_pct", std::round(r.success_pct * 100) / 100},
                      {"rows", r.rows},
                      {"late_cycles", r.late_cycles},
                      {"sim_s", r.sim_s}};
  if (!r.limited_by.empty()) j["limited_by"] = r.limited_by;
  // The tray map: every cell's fate, for plots and for checking a run by hand.
  nlohmann::json cells = nlohmann::json::array();
  for (const auto& c : r.cells_detail)
    cells.push_back({{"tray", c.tray}, {"row", c.row}, {"column", c.column}, {"fate", plant::to_string(c.fate)},
                     {"grip_n", std::round(c.pick.grip_force_n * 1000) / 1000},
                     {"pull_n", std::round(c.pick.pull_out_force_n * 1000) / 1000},
                     {"depth_mm", std::round(c.insertion_depth_mm * 100) / 100},
                     {"clamp_start_mm", std::round(c.clamp_start_mm * 100) / 100},
                     {"insertion_speed_mm_s", std::round(c.insertion_speed_mm_s * 10) / 10},
                     {"mass_lost", std::round(c.pick.mass_lost_fraction * 1000) / 1000},
                     {"landing_error_mm", std::round(c.landing_error_mm * 100) / 100},
                     {"swing_deg", std::round(c.swing_deg * 100) / 100}});
  j["cells_detail"] = cells;
  nlohmann::json cycles = nlohmann::json::array();
  for (const auto& c : r.cycles) {
    nlohmann::json steps = nlohmann::json::object();
    for (const auto& [name, sec] : c.step_s) steps[name] = std::round(sec * 1e4) / 1e4;
    cycles.push_back({{"tray", c.tray}, {"row", c.row}, {"start_s", hal::to_seconds(c.start)},
                      {"end_s", hal::to_seconds(c.end)}, {"late_s", hal::to_seconds(c.late)}, {"steps", steps}});
  }
  j["cycles"] = cycles;
  if (r.alarm) j["alarm"] = *r.alarm;
  return j;
}

rig::Progress progress_bar(bool enabled, double rate) {
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "%4.0f/min ", rate);
  auto bar = std::make_shared<ProgressBar>(enabled, "rows", prefix);
  if (!bar->on()) return {};
  return [bar](int done, int total) { bar->show(static_cast<std::size_t>(done), static_cast<std::size_t>(total)); };
}

// One bar over every run of a --seeds study, on a terminal only.
StudyProgress study_progress(bool enabled) {
  auto bar = std::make_shared<ProgressBar>(enabled, "runs");
  if (!bar->on()) return {};
  return [bar](int done, int total, double rate, std::uint64_t seed) {
    char note[64];
    std::snprintf(note, sizeof note, " (%g/min, seed %llu)", rate, static_cast<unsigned long long>(seed));
    bar->show(static_cast<std::size_t>(done), static_cast<std::size_t>(total), note);
  };
}

void print_table(const std::vector<rig::RateResult>& rows, const Options& o) {
  std::printf("cycle test: %d-cell trays x %d, seed %llu, plug model %s%s\n", o.test.tray_cells, o.test.trays,
              static_cast<unsigned long long>(o.test.seed), o.test.plug.c_str(),
              o.test.backend.hal == "modbus" ? (", plant-server at " + o.test.backend.endpoint).c_str() : "");
  std::printf("%-9s %7s %9s %6s %10s %6s %6s %6s %8s\n", "rate/min", "cycle_s", "achieved", "cells",
              "seedlings", "S1", "S2", "S3", "S %");
  for (const auto& r : rows) {
    std::printf("%-9.1f %7.3f %9.2f %6d %10d %6d %6d %6d %8.2f\n", r.rate_per_min, r.cycle_s,
                r.achieved_rate_per_min, r.cells, r.seedlings, r.pick_failures, r.broken,
                r.drop_failures, r.success_pct);
  }
  if (o.test.tray_cells == 72) {
    std::printf("trial (%s, 72-cell cucumber, 2 trays per rate):\n", kTrialSource);
    for (const auto& p : kTrialTable7)
      std::printf("%-9.1f %7.3f %9s %6d %10d %6d %6d %6d %8.2f\n", p.rate_per_min, 60.0 / p.rate_per_min, "-", p.cells,
                  p.seedlings, p.s1, p.s2, p.s3, p.s_pct);
  }
  std::printf("S1 not picked, S2 broken plug, S3 missed the cup; S %% = success over seedlings present\n");
  for (const auto& r : rows) {
    if (r.late_cycles > 0)
      std::printf("warning: at %.1f/min %d of %d rows started late; bottleneck: %s\n", r.rate_per_min,
                  r.late_cycles, r.rows, r.limited_by.c_str());
    if (r.alarm) std::printf("ALARM at %.1f/min: %s\n", r.rate_per_min, r.alarm->c_str());
  }
}

// Highest rate whose every row keeps its slot: step up by 1/min, then halve the step.
std::pair<double, std::string> find_max_rate(const Options& o) {
  rig::CycleTestOptions t = o.test;
  t.trays = 1;
  const rig::ConfigFolder config = config_folder(o.common);
  auto keeps_up = [&](double rate, std::string* why) {
    const rig::RateResult r = rig::run_cycle_test(config, t, rate);
    if (why) *why = r.limited_by.empty() ? (r.alarm ? *r.alarm : "") : r.limited_by;
    return !r.alarm && r.late_cycles == 0;
  };
  std::string why;
  double lo = 16.0;
  if (!keeps_up(lo, &why)) return {0.0, why};
  double step = 4.0, hi = lo;
  while (step >= 0.125) {
    if (keeps_up(hi + step, &why)) {
      hi += step;
      lo = hi;
    } else {
      step /= 2;
    }
    if (hi > 200) break;
  }
  keeps_up(lo + 0.125, &why);  // name what stops the next rate up
  return {lo, why};
}

void run(Options& o) {
  if (!o.picks_file.empty() && (o.max_rate || o.seeds > 1))
    throw rowfeed::ConfigError("--picks: records one run; not with --max-rate or --seeds");
  if (o.max_rate) {
    const auto [rate, why] = find_max_rate(o);
    std::printf("max rate: %.2f picks/min on the %d-cell recipe (every row in its slot)\n", rate,
                o.test.tray_cells);
    std::printf("limited by: %s\n", why.empty() ? "-" : why.c_str());
    if (!o.json_file.empty())
      write_file_atomic(o.json_file, nlohmann::json{{"tray", o.test.tray_cells},
                                                    {"seed", o.test.seed},
                                                    {"plug", o.test.plug},
                                                    {"max_rate_per_min", rate},
                                                    {"limited_by", why}}
                                             .dump(2) +
                                         "\n");
    return;
  }
  if (o.seeds > 1) {
    const SeedStudy study = run_seeds(config_folder(o.common), o.test, o.rates, o.seeds, study_progress(o.progress));
    std::fputs(format_seed_study(study).c_str(), stdout);
    std::fflush(stdout);
    if (!o.json_file.empty()) write_file_atomic(o.json_file, to_json(study).dump(2) + "\n");
    if (const int n = study.alarmed(); n > 0) {
      std::fprintf(stderr, "rowfeed: %d of %d runs stopped on an alarm\n", n, study.total_runs());
      throw CLI::RuntimeError(3);
    }
    return;
  }
  // The picks appear whole when every rate has run, or not at all (the previous file kept).
  std::unique_ptr<AtomicOutput> picks;
  if (!o.picks_file.empty()) picks = std::make_unique<AtomicOutput>(o.picks_file);
  if (!o.json_file.empty()) check_writable(o.json_file);  // before the run, not after it
  std::vector<rig::RateResult> results;
  const rig::ConfigFolder config = config_folder(o.common);
  for (double rate : o.rates) {
    rig::CycleTestOptions t = o.test;
    if (picks)
      t.on_pick = [&picks, rate, plug = o.test.plug](const PickRecord& r) {
        nlohmann::json j = tools::to_json(r);
        j["rate_per_min"] = rate;
        j["plug"] = plug;
        *picks << j.dump() << '\n';
      };
    results.push_back(rig::run_cycle_test(config, t, rate, progress_bar(o.progress, rate)));
  }
  if (picks) picks->commit();
  print_table(results, o);
  if (!o.json_file.empty()) {
    nlohmann::json j = {{"tray", o.test.tray_cells}, {"seed", o.test.seed}, {"plug", o.test.plug},
                        {"trays", o.test.trays}, {"rates", nlohmann::json::array()}};
    for (const auto& r : results) j["rates"].push_back(to_json(r));
    write_file_atomic(o.json_file, j.dump(2) + "\n");
  }
  for (const auto& r : results)
    if (r.alarm) throw CLI::RuntimeError(3);
}

}  // namespace

void register_cycletest(CLI::App& app) {
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand("cycletest", "the 16/20/24 picks-per-minute field trial in simulation");
  add_common_options(*cmd, o->common);
  // modbus: against `rowfeed plant-server --lockstep`, always in lockstep (a cycle test runs on
  // the simulated clock); each rate rebuilds the server's world and reads its score.
  add_backend_options(*cmd, o->test.backend, false);
  cmd->add_option("--tray", o->test.tray_cells, "tray type: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  add_number_list(*cmd, "--rates", o->rates, "picks (rows) per minute, comma separated", 0.5, 120.0, "/min");
  cmd->add_option("--trays", o->test.trays, "trays per rate")->check(integer_in(1, 100))->capture_default_str();
  cmd->add_option("--seed", o->test.seed, "seed of the run's one random generator")
      ->check(seed_value())
      ->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "run this many seeds (seed, seed+1, ...): means, pooled figures with 95 % intervals beside the trial; alarmed runs apart")
      ->check(integer_in(1, 1000));
  cmd->add_option("--dem-params", o->test.dem_params_file, "--plug dem: DEM parameters, JSON (keys of DemParams, e.g. inertia_scale)");
  // The registry is the one list of plug models: a model added there is offered here.
  cmd->add_option("--plug", o->test.plug, "plug model: " + rig::plug_models().summary())
      ->check(CLI::IsMember(rig::plug_models().names()))
      ->capture_default_str();
  cmd->add_option("--recipe", o->test.recipe_file, "recipe JSON (default config/recipes/tray<N>.json)");
  cmd->add_option("--fault", o->test.faults, "inject a plant fault NAME:KIND[@SECONDS]");
  cmd->add_option("--json", o->json_file, "write the results as JSON");
  cmd->add_option("--picks", o->picks_file,
                  "write every pick (needle path, seedling, outcome) as a JSON line; replay one with dem --replay");
  auto trace = std::make_shared<std::string>();  // hook of `rowfeed trace` (trace_recorder.hpp)
  cmd->add_option("--trace", *trace, "also record the first rate's run: FILE.vcd, .csv or .jsonl");
  cmd->add_flag("--max-rate", o->max_rate, "find the highest rate the mechanics keep up with");
  cmd->add_flag("!--no-progress", o->progress, "no progress bar");
  cmd->callback([o, trace] {
    apply_log_level(o->common.log_level);
    if (o->test.backend.hal == "modbus") {
      // The server decides the picks and keeps the plant's signals; these record them here.
      if (!o->picks_file.empty())
        throw rowfeed::ConfigError("--picks: the picks are decided inside the plant-server; record them with --hal sim");
      if (!trace->empty())
        throw rowfeed::ConfigError("--trace: records a sim run; over Modbus use `rowfeed trace --hal modbus --lockstep`");
    }
    if (!trace->empty()) trace_cycle_test(config_folder(o->common), o->test, o->rates.front(), *trace);
    run(*o);
  });
}

}  // namespace rowfeed::tools
