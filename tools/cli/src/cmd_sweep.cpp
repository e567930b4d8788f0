// `rowfeed sweep` and `rowfeed merge`: parameter studies (tools/reports/sweep.hpp), run whole
// or as shards into part files, and the parts merged into the report.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "progress_bar.hpp"
#include "rig/cycle_test.hpp"
#include "tools/cli/app.hpp"
#include "tools/cli/commands.hpp"
#include "tools/reports/atomic_file.hpp"
#include "tools/reports/sweep.hpp"

namespace rowfeed::tools {

namespace {

struct Outputs {
  std::string json_file, csv_file, svg_dir;
};

struct SweepOptions {
  CommonOptions common;
  std::string design;
  std::vector<std::string> factors, sets;
  int seeds = 1, runs = 0, jobs = 1, tray = 72, trays = 2;
  std::uint64_t seed = 1;
  double rate = 24.0;
  std::string plug = "analytic";
  std::string study, response;
  bool plug_given = false, trays_given = false, rate_given = false;
  std::string shard, parts_dir = ".";
  Outputs out;
  bool progress = true, list = false;
};

void add_outputs(CLI::App& cmd, Outputs& o) {
  cmd.add_option("--json", o.json_file, "write the report as JSON (the design, every run, the tables)");
  cmd.add_option("--csv", o.csv_file, "write one line per run as CSV");
  cmd.add_option("--svg-dir", o.svg_dir, "write main-effect-FACTOR.svg for every factor into this folder");
}

// One bar over the runs with the time left, on a terminal only.
sweep::Progress progress_bar(bool enabled) {
  auto bar = std::make_shared<ProgressBar>(enabled, "runs");
  if (!bar->on()) return {};
  return [bar](int done, int total) { bar->show(static_cast<std::size_t>(done), static_cast<std::size_t>(total)); };
}

// Prints the report, writes what was asked, and exits 3 when a run stopped on an alarm.
void finish(const sweep::Report& report, const Outputs& out) {
  std::fputs(sweep::format_report(report).c_str(), stdout);
  std::fflush(stdout);
  sweep::write_outputs(report, out.json_file, out.csv_file, out.svg_dir);
  if (report.alarmed > 0) {
    std::fprintf(stderr, "rowfeed: %d of %zu runs stopped on an alarm; the sweep has no analysis\n", report.alarmed,
                 report.runs.size());
    throw CLI::RuntimeError(3);
  }
}

void list_parameters() {
  std::printf("%-36s %-8s %-18s %-9s %s\n", "parameter", "unit", "range", "studies", "meaning");
  for (const auto& p : sweep::parameters()) {
    std::string range;
    if (!p.allowed.empty())
      for (double v : p.allowed) range += (range.empty() ? "" : ",") + std::to_string(static_cast<int>(v));
    else {
      char b[64];
      std::snprintf(b, sizeof b, "[%g, %g]", p.min, p.max);
      range = b;
    }
    const char* studies = p.in_cycle_test && p.in_pick ? "both" : p.in_pick ? "pick" : "cycletest";
    std::printf("%-36s %-8s %-18s %-9s %s\n", p.name.c_str(), p.unit.c_str(), range.c_str(), studies, p.about.c_str());
  }
  for (sweep::Study st : {sweep::Study::cycle_test, sweep::Study::dem_pick}) {
    std::printf("\nresponses of --study %s (--response; the first is the default):\n", sweep::to_string(st));
    for (const auto& r : sweep::responses(st))
      std::printf("  %-20s %-4s %-6s %s\n", r.name.c_str(), r.unit.c_str(), r.higher_is_better ? "higher" : "lower",
                  r.about.c_str());
  }
}

void run_sweep(const SweepOptions& o) {
  if (o.list) return list_parameters();
  sweep::DesignRequest req;
  for (const auto& f : o.factors) req.factors.push_back(sweep::parse_factor(f));
  for (const auto& s : o.sets) req.fixed.push_back(sweep::parse_setting(s));
  bool uniform = false;
  for (const auto& f : req.factors) uniform = uniform || f.uniform;
  // A study of picks is the hu2022 design by default, and its design is one of picks.
  const bool hu = o.design == "hu2022";
  req.study = !o.study.empty() ? sweep::parse_study(o.study) : hu ? sweep::Study::dem_pick : sweep::Study::cycle_test;
  const bool picks = req.study == sweep::Study::dem_pick;
  req.kind = !o.design.empty()      ? sweep::parse_kind(o.design)
             : req.factors.empty()  ? (picks ? sweep::Kind::hu2022 : sweep::Kind::l9)
             : uniform              ? sweep::Kind::montecarlo
                                    : sweep::Kind::factorial;
  if (picks) {
    if (o.trays_given) throw ConfigError("--trays: a pick study runs one pick a run, not trays");
    if (o.rate_given) throw ConfigError("--rate: a pick study follows HU 2022's claw path, not a machine rate");
  }
  req.response = !o.response.empty() ? o.response : sweep::responses(req.study).front().name;
  if (o.runs > 0 && req.kind != sweep::Kind::montecarlo)
    throw ConfigError("--runs: only for --design montecarlo (the other designs have their points)");
  req.seeds = o.seeds;
  req.base_seed = o.seed;
  req.tray_cells = o.tray;
  req.trays = o.trays;
  req.rate_per_min = o.rate;
  req.plug = picks && !o.plug_given ? "dem" : o.plug;
  req.mc_runs = o.runs;
  const rig::ConfigFolder config = config_folder(o.common);
  req.config_digest = sweep::config_digest(config.dir);
  const sweep::Design design = sweep::make_design(req);
  sweep::check_design(config, design);  // every point's recipe and settings, before any run

  if (!o.shard.empty()) {
    if (!o.out.json_file.empty() || !o.out.csv_file.empty() || !o.out.svg_dir.empty())
      throw ConfigError("--shard: a shard writes a part file; `rowfeed merge` the parts for --json, --csv, --svg-dir");
    const auto [shard, shards] = sweep::parse_shard(o.shard);
    // Shards of one sweep start at once on a cluster: each makes the folder if it is missing.
    std::error_code ec;
    std::filesystem::create_directories(o.parts_dir, ec);
    if (ec) throw WriteError(o.parts_dir + ": cannot create the parts folder: " + ec.message());
    const std::string path = (std::filesystem::path(o.parts_dir) / sweep::part_name(design, shard, shards)).string();
    const auto [first, last] = sweep::shard_runs(design, shard, shards);
    std::string why;
    if (std::filesystem::exists(path)) {
      if (sweep::read_part(path, &why)) {
        std::printf("shard %d/%d of sweep %s: already complete in %s (runs %d-%d); skipped\n", shard, shards,
                    design.digest().c_str(), path.c_str(), first + 1, last);
        return;
      }
      std::fprintf(stderr, "rowfeed: %s is not complete: %s; running shard %d/%d again\n", path.c_str(), why.c_str(),
                   shard, shards);
    }
    check_writable(path);
    const auto runs = sweep::run_range(config, design, first, last, o.jobs, progress_bar(o.progress));
    write_file_atomic(path, sweep::part_text(design, shard, shards, runs));
    int alarmed = 0;
    for (const auto& r : runs) alarmed += r.result.alarm ? 1 : 0;
    std::printf("shard %d/%d of sweep %s: runs %d-%d of %d written to %s%s\n", shard, shards, design.digest().c_str(),
                first + 1, last, design.runs(), path.c_str(),
                alarmed ? (" (" + std::to_string(alarmed) + " stopped on an alarm)").c_str() : "");
    return;
  }
  sweep::check_outputs(o.out.json_file, o.out.csv_file, o.out.svg_dir);
  auto runs = sweep::run_range(config, design, 0, design.runs(), o.jobs, progress_bar(o.progress));
  finish(sweep::make_report(design, std::move(runs)), o.out);
}

}  // namespace

void register_sweep(CLI::App& app) {
  auto o = std::make_shared<SweepOptions>();
  auto* cmd = app.add_subcommand("sweep", "parameter studies: TIAN 2023's L9 orthogonal test, factorial, one-factor and Monte-Carlo sweeps");
  add_common_options(*cmd, o->common);
  cmd->add_option("--design", o->design,
                  "L9 (TIAN 2023 orthogonal test; default without --factor), factorial (default with level lists), "
                  "single (one factor at a time), montecarlo (default with uniform:LO:HI), hu2022 (HU 2022's "
                  "depth x clamp-start DEM study; default of --study pick without --factor)");
  cmd->add_option("--study", o->study,
                  "what a run is: cycletest (a cycle test of the machine, default) or pick (one DEM pick on HU 2022's "
                  "claw path)");
  cmd->add_option("--response", o->response,
                  "the figure the analysis takes (cycletest: success_pct; pick: force_p90_n by default); names: --list");
  cmd->add_option("--factor", o->factors,
                  "NAME=V1,V2,... or NAME=uniform:LO:HI (repeatable); names: --list");
  cmd->add_option("--set", o->sets, "NAME=VALUE for every run (repeatable)");
  cmd->add_option("--seeds", o->seeds, "replicates of every point: seeds SEED, SEED+1, ...")->check(integer_in(1, 1000));
  cmd->add_option("--seed", o->seed, "first seed")->check(seed_value())->capture_default_str();
  cmd->add_option("--runs", o->runs, "montecarlo: points to draw")->check(integer_in(1, 10000));
  cmd->add_option("--tray", o->tray, "tray type where no factor sets it: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  cmd->add_option("--trays", o->trays, "trays a run (TIAN 2023: 2)")->check(integer_in(1, 100))->capture_default_str();
  cmd->add_option("--rate", o->rate, "picks per minute where no factor sets it")
      ->check(number_in(0.5, 120.0, "/min"))
      ->capture_default_str();
  cmd->add_option("--plug", o->plug, "plug model: " + rig::plug_models().summary())
      ->check(CLI::IsMember(rig::plug_models().names()))
      ->capture_default_str();
  cmd->add_option("--jobs", o->jobs, "runs at once (threads); results do not depend on it")
      ->check(integer_in(1, 256))
      ->capture_default_str();
  cmd->add_option("--shard", o->shard, "I/N: run the I-th of N parts into a part file (merge them with rowfeed merge)");
  cmd->add_option("--parts-dir", o->parts_dir, "--shard: folder of the part files (made if missing)")->capture_default_str();
  add_outputs(*cmd, o->out);
  cmd->add_flag("!--no-progress", o->progress, "no progress bar");
  cmd->add_flag("--list", o->list, "list the parameters a factor can name, with units and ranges");
  cmd->callback([o, cmd] {
    apply_log_level(o->common.log_level);
    o->plug_given = cmd->count("--plug") > 0;
    o->trays_given = cmd->count("--trays") > 0;
    o->rate_given = cmd->count("--rate") > 0;
    run_sweep(*o);
  });

  auto parts = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<Outputs>();
  auto* merge = app.add_subcommand("merge", "combine the part files of a sharded sweep into its report");
  merge->add_option("parts", *parts, "part files (every shard once)")->required();
  add_outputs(*merge, *out);
  merge->callback([parts, out] {
    std::vector<sweep::Part> read;
    for (const auto& p : *parts) {
      std::string why;
      auto part = sweep::read_part(p, &why);
      if (!part) throw ConfigError(p + ": not a complete part file: " + why);
      read.push_back(std::move(*part));
    }
    sweep::check_outputs(out->json_file, out->csv_file, out->svg_dir);
    sweep::Design design;
    auto runs = sweep::merge_parts(read, *parts, &design);
    finish(sweep::make_report(design, std::move(runs)), *out);
  });
}

}  // namespace rowfeed::tools
