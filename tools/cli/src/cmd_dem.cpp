// `rowfeed dem …` and `rowfeed bench dem`: the DEM plug model from the command line. Wall
// time is measured here, in tools/, and passed into the results; the library reads no clock.
#include "cmd_dem.hpp"

#include "cmd_dem_validate.hpp"
#include "progress_bar.hpp"

#include <time.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "common/config_error.hpp"
#include "plant/dem/dem_plug_model.hpp"
#include "plant/dem/engine.hpp"
#include "plant/dem/pick.hpp"
#include "tools/cli/app.hpp"
#include "rig/cycle_test.hpp"
#include "tools/reports/atomic_file.hpp"
#include "tools/reports/pick_record.hpp"

namespace rowfeed::tools {

namespace {
namespace dem = rowfeed::plant::dem;
using Clock = std::chrono::steady_clock;

// CPU seconds of the calling thread (the pick runs on it): less disturbed than the wall time
// when other jobs share the cores.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct DemOptions {
  std::optional<double> depth_mm;
  std::optional<double> clamp_start_mm;  ///< negative: the needles start closing above the plug
  double speed_mm_s = 280.0;
  double moisture_pct = 40.0;
  double root_binding = 1.0;
  double height_mm = 50.0;
  int particles = 0;
  int tray = 72;
  std::uint64_t seed = 1;
  std::string json_path, vtk_dir, params_path, cache_dir, fit_path, replay_path, check_path;
  std::string table_path;  ///< empty: <config>/../data/surrogate_72.json
  bool machine_paths = false;
  double rate_per_min = 24.0;
  CommonOptions common;
  int replay_pick = 1;
  double compress_mm = 0.0;
  unsigned threads = 0;
  int variants = 1;
  bool validate = false, small = false, progress = true;
  std::string engine;  ///< --engine: reference | fast (empty: the params' choice)
};

std::string packing_cache_dir(const std::string& option) {
  return option.empty() ? dem::default_packing_cache_dir() : option;
}

dem::DemParams load_params(const DemOptions& o) {
  dem::DemParams p;
  if (!o.params_path.empty()) p = dem::dem_params_from_json(rowfeed::load_json_file(o.params_path), o.params_path);
  if (o.particles != 0) {
    if (o.particles < 20 || o.particles > 200000)
      throw rowfeed::ConfigError("dem: --particles: expected 20..200000, got " + std::to_string(o.particles));
    p.target_particles = o.particles;
    p.radius_min_mm = 0.0;
  }
  if (o.engine == "reference") p.engine = dem::EngineKind::reference;
  else if (o.engine == "fast") p.engine = dem::EngineKind::fast;
  return p;
}

nlohmann::json result_json(const dem::PickResult& r) {
  return {{"lifted", r.lifted},
          {"broken", r.broken},
          {"mass_lost_fraction", r.mass_lost_fraction},
          {"lift_mm", r.lift_mm},
          {"plug_rise_mm", r.plug_rise_mm},
          {"pull_out_force_n", r.pull_out_force_n},
          {"root_bonds_broken", r.root_bonds_broken},
          {"root_bonds_total", r.root_bonds_total},
          {"force_p10_n", r.force_p10_n},
          {"force_p90_n", r.force_p90_n},
          {"overlap_p10_mm", r.overlap_p10_mm},
          {"overlap_p90_mm", r.overlap_p90_mm},
          {"grip_force_n", r.grip_force_n},
          {"contacts_per_particle", r.contacts_per_particle},
          {"release_speed_mm_s", r.release_speed_mm_s},
          {"drop_simulated", r.drop_simulated},
          {"released", r.released},
          {"release_delay_s", r.release_delay_s},
          {"particles", r.particles},
          {"steps", r.steps},
          {"neighbour_builds", r.neighbour_builds},
          {"entry_max_speed_mm_s", r.entry_max_speed_mm_s},
          {"entry_max_speed_t_s", r.entry_max_speed_t_s},
          {"approach_mm", r.approach_mm},
          {"approach_s", r.approach_s},
          {"needle_start_gap_mm", r.needle_start_gap_mm},
          {"dt_s", r.dt_s},
          {"rayleigh_time_s", r.rayleigh_time_s},
          {"sim_time_s", r.sim_time_s},
          {"wall_s", r.wall_s}};
}

void write_json(const std::string& path, const nlohmann::json& j) { write_file_atomic(path, j.dump(2) + "\n"); }

void run_fit(const DemOptions& o) {
  dem::DemModelOptions mo;
  mo.params = load_params(o);
  mo.params.drop_open_s = 0.0;  // the table holds pick outputs only
  // Fit at the resolution the model runs at: a 400-particle plug breaks far more often than the
  // calibrated 1200-particle default (bond and adhesion effects do not scale with r).
  mo.cache_dir = packing_cache_dir(o.cache_dir);
  mo.threads = o.threads;
  const auto t0 = Clock::now();
  if (o.variants < 1 || o.variants > 16)
    throw ConfigError("dem: --variants: expected 1..16, got " + std::to_string(o.variants));
  const dem::SurrogateFitSpec spec = o.machine_paths ? rig::machine_fit_spec(config_folder(o.common), o.rate_per_min) : dem::hu2022_fit_spec();
  const ProgressBar bar(o.progress, "DEM runs");
  const dem::SurrogateFit fit =
      dem::fit_surrogate(mo, o.variants, 12, spec, [&bar](std::size_t done, std::size_t total) { bar.show(done, total); });
  nlohmann::json j = fit.to_json();
  j["tray"] = 72;
  j["target_particles"] = mo.params.target_particles;
  j["paths"] = spec.paths;
  char rate[32];
  std::snprintf(rate, sizeof rate, "%g", o.rate_per_min);
  j["regenerate"] = "rowfeed dem --fit-surrogate data/surrogate_72.json --variants " + std::to_string(o.variants) +
                    (o.machine_paths ? std::string(" --machine-paths --rate ") + rate : std::string());
  j["variants"] = o.variants;
  write_json(o.fit_path, j);
  std::printf("surrogate: %d DEM runs in %.1f s wall, written to %s\n", fit.dem_runs,
              seconds_since(t0), o.fit_path.c_str());
  std::printf("fit error at %d off-grid points: rms mass lost %.4f, rms pull-out %.4f N, lifted agrees %.0f %%\n",
              fit.check_points, fit.rms_mass_lost, fit.rms_pull_out_n, 100.0 * fit.lifted_agreement);
}

void print_pick(const plant::PickConditions& c, const plant::Seedling& s, const dem::PickResult& r);

void create_vtk_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw rowfeed::ConfigError("dem: --vtk: cannot create " + dir + ": " + ec.message());
}

// One pick recorded by `cycletest --picks`, run again on the packing and bonds the cycle
// test's DEM model gave that cell: same parameters, same bits.
void run_replay(const DemOptions& o) {
  const PickRecord rec = load_pick_record(o.replay_path, o.replay_pick);
  if (!rec.seedling.present) throw rowfeed::ConfigError("dem: --replay: pick " + std::to_string(o.replay_pick) + " is an empty cell");
  dem::DemModelOptions mo;
  mo.params = load_params(o);
  mo.cache_dir = packing_cache_dir(o.cache_dir);
  dem::DemPlugModel model(mo);
  dem::PlugSetup setup = model.setup_for(rec.conditions, rec.seedling);
  if (!o.vtk_dir.empty()) {
    create_vtk_dir(o.vtk_dir);
    setup.vtk_dir = o.vtk_dir;
  }
  const auto& pk = *setup.packing;
  std::printf("replay: %s pick %d (%zu path samples over %.3f s), plug %zu particles\n", o.replay_path.c_str(),
              o.replay_pick, rec.conditions.path.size(), rec.conditions.path.back().t_s, pk.size());
  const auto t0 = Clock::now();
  dem::PickResult r = dem::run_pick(setup, rec.conditions);
  r.wall_s = seconds_since(t0);
  print_pick(rec.conditions, rec.seedling, r);
  std::printf("  recorded: lifted %s, broken %s, mass lost %.3f, pull-out force %.3f N\n",
              rec.outcome.lifted ? "yes" : "no", rec.outcome.broken ? "yes" : "no",
              rec.outcome.mass_lost_fraction, rec.outcome.pull_out_force_n);
  if (!o.json_path.empty()) write_json(o.json_path, result_json(r));
}

// A surrogate table against cells another model decided (recorded by cycletest --picks).
void run_check_surrogate(const DemOptions& o) {
  // The default table sits in the data folder beside the config folder; the output names it
  // beside the config folder as shown (data/surrogate_72.json for the built-in default).
  const auto beside_config = [](const std::string& config_dir) {
    return (std::filesystem::path(config_dir) / ".." / "data" / "surrogate_72.json").lexically_normal().string();
  };
  const std::string table_path = o.table_path.empty() ? beside_config(o.common.config_dir) : o.table_path;
  const std::string table_shown = o.table_path.empty() ? beside_config(shown_config_dir(o.common)) : o.table_path;
  const auto table = dem::SurrogatePlugModel::load(table_path).table();
  const auto loaded = load_pick_records(o.check_path);
  std::vector<PickRecord> records;
  std::string models;
  for (const auto& [r, plug] : loaded) {
    records.push_back(r);
    const std::string name = plug.empty() ? "unnamed" : plug;
    if (models.find(name) == std::string::npos) models += (models.empty() ? "" : ", ") + name;
  }
  const SurrogateCheck c = check_surrogate(table, records);
  if (c.picks == 0) throw rowfeed::ConfigError("dem: --check-surrogate: " + o.check_path + " holds no pick of a seedling");
  std::printf("surrogate %s against %d picks of %s (plug model: %s)\n", table_shown.c_str(), c.picks,
              o.check_path.c_str(), models.c_str());
  std::printf("                recorded      table  rms difference\n");
  std::printf("mass lost      %9.3f  %9.3f  %9.3f\n", c.recorded_mass_lost, c.table_mass_lost, c.rms_mass_lost);
  std::printf("pull-out N     %9.3f  %9.3f  %9.3f  (correlation %.2f)\n", c.recorded_pull_out_n,
              c.table_pull_out_n, c.rms_pull_out_n, c.pull_out_correlation);
  std::printf("lifted         %9d  %9.1f  (expected: sum of p_lifted)\n", c.recorded_lifted, c.table_lifted);
  std::printf("broken         %9d  %9.1f  (expected: sum of p_broken)\n", c.recorded_broken, c.table_broken);
  if (models != "dem")
    std::printf("note: the records are not all from --plug dem; the check compares the table with what decided them\n");
}

void run_dem(const DemOptions& o) {
  // Outputs that cannot be written are found before minutes of simulation, not after.
  for (const std::string* out : {&o.json_path, &o.fit_path})
    if (!out->empty()) check_writable(*out);
  if (o.small && !o.validate) throw rowfeed::ConfigError("dem: --small: only with --validate");
  if (o.validate) {
    if (!o.engine.empty()) throw rowfeed::ConfigError("dem: --engine: --validate runs both engines");
    ValidateOptions v;
    v.params = load_params(o);
    v.cache_dir = packing_cache_dir(o.cache_dir);
    v.json_path = o.json_path;
    v.small = o.small;
    v.progress = o.progress;
    v.threads = o.threads;
    v.common = o.common;
    return run_dem_validate(v);
  }
  if (!o.check_path.empty()) return run_check_surrogate(o);
  if (!o.fit_path.empty()) return run_fit(o);
  if (!o.replay_path.empty()) return run_replay(o);
  dem::DemParams params = load_params(o);
  const dem::CellGeometry cell = dem::CellGeometry::for_tray(o.tray);
  if (o.compress_mm <= 0) {  // refuse bad pick input before paying for the filling
    if (!o.depth_mm || !o.clamp_start_mm)
      throw rowfeed::ConfigError("dem: --depth and --clamp-start are required (mm)");
    (void)dem::hu2022_path(*o.depth_mm, *o.clamp_start_mm, o.speed_mm_s);
  }
  dem::PackingCache cache(packing_cache_dir(o.cache_dir));
  auto t0 = Clock::now();
  dem::PlugSetup setup;
  setup.params = params;
  setup.packing = cache.get(params, cell, o.seed);
  const double fill_wall = seconds_since(t0);
  setup.seedling.moisture_pct = o.moisture_pct;
  setup.seedling.root_binding = o.root_binding;
  setup.seedling.height_mm = o.height_mm;
  setup.seedling.seed = o.seed;
  const auto& pk = *setup.packing;
  const double tr = dem::rayleigh_time_s(pk.r_min_mm * 1e-3, params.particle) * std::sqrt(params.inertia_scale);
  std::printf("plug: %zu particles, r %.3f-%.3f mm, solid fraction %.3f, %.2f contacts/particle, top %.2f mm (fill %.2f s wall)\n",
              pk.size(), pk.r_min_mm, pk.r_max_mm, pk.solid_fraction, pk.contacts_per_particle,
              pk.top_mm, fill_wall);
  if (o.compress_mm > 0) {
    t0 = Clock::now();
    const auto curve = dem::compression_test(setup, o.compress_mm);
    nlohmann::json j = nlohmann::json::array();
    std::printf("x_mm  dem_force_n  measured_force_n (TIAN et al. 2023 F(x))\n");
    for (auto [x, f] : curve) {
      const double fm = 0.0650 * x * x * x - 0.6742 * x * x + 3.6020 * x - 0.7548;
      std::printf("%5.2f  %10.4f  %10.4f\n", x, f, fm);
      j.push_back({{"x_mm", x}, {"force_n", f}, {"measured_n", fm}});
    }
    std::printf("compression test: %.1f s wall\n", seconds_since(t0));
    if (!o.json_path.empty()) write_json(o.json_path, {{"compression", j}});
    return;
  }
  plant::PickConditions c = dem::hu2022_conditions(o.tray, *o.depth_mm, *o.clamp_start_mm, o.speed_mm_s);
  if (!o.vtk_dir.empty()) {
    create_vtk_dir(o.vtk_dir);
    setup.vtk_dir = o.vtk_dir;
  }
  const double dt_pick = dem::time_step_s(params, pk.r_min_mm * 1e-3);
  std::printf("time step %.3g s = %.3f x Rayleigh time %.3g s (r = %.3f mm, inertia x%g, spin inertia x%g), %s engine, %s contacts\n",
              dt_pick, dt_pick / tr, tr, pk.r_min_mm, params.inertia_scale, params.rotational_inertia_scale,
              dem::engine_name(params.engine), dem::contact_law_name(params.contact_law));
  t0 = Clock::now();
  dem::PickResult r = dem::run_pick(setup, c);
  r.wall_s = seconds_since(t0);
  print_pick(c, setup.seedling, r);
  if (!o.json_path.empty()) write_json(o.json_path, result_json(r));
}

void print_pick(const plant::PickConditions& c, const plant::Seedling& s, const dem::PickResult& r) {
  std::printf("pick: depth %.1f mm, clamp start %.1f mm, speed %.0f mm/s, moisture %.0f %%, root binding %.2f\n",
              c.insertion_depth_mm, c.clamp_start_depth_mm, c.insertion_speed_mm_s, s.moisture_pct,
              s.root_binding);
  std::printf("  lifted %s, broken %s, mass lost %.3f, pull-out force %.3f N, grip force %.3f N\n",
              r.lifted ? "yes" : "no", r.broken ? "yes" : "no", r.mass_lost_fraction,
              r.pull_out_force_n, r.grip_force_n);
  std::printf("  root bonds broken %d of %d\n", r.root_bonds_broken, r.root_bonds_total);
  if (r.drop_simulated)
    std::printf("  drop: %s, %.1f ms after the needles start opening, leaving at %.0f mm/s downward\n",
                r.released ? "released" : "STUCK on the needles", r.release_delay_s * 1e3,
                r.release_speed_mm_s);
  std::printf("  inter-particle force p10-p90 %.3g-%.3g N, overlap p10-p90 %.3g-%.3g mm (at grip)\n",
              r.force_p10_n, r.force_p90_n, r.overlap_p10_mm, r.overlap_p90_mm);
  std::printf("  %d particles, %llu steps of %.3g s (%.3f s simulated) in %.2f s wall, %zu neighbour builds\n", r.particles,
              static_cast<unsigned long long>(r.steps), r.dt_s, r.sim_time_s, r.wall_s,
              r.neighbour_builds);
  std::printf("  fastest particle while the needles enter and close: %.0f mm/s at %.1f ms\n", r.entry_max_speed_mm_s,
              r.entry_max_speed_t_s * 1e3);
  if (r.approach_mm > 0)
    std::printf("  approach: the needles start %.2f mm above the path's first pose, %.1f ms before it (nearest particle %.2f mm off)\n",
                r.approach_mm, r.approach_s * 1e3, r.needle_start_gap_mm);
  else
    std::printf("  no approach: nearest particle %.2f mm off a needle at the start\n", r.needle_start_gap_mm);
}

// ---- bench ---------------------------------------------------------------------

struct BenchDemOptions {
  bool peer = false;
  int steps = 0;
  int warm = 0;
  int particles = 0;
  std::string cache_dir;
  bool no_pick = false;
  std::string engine = "reference";
  std::string params_path;
};

void bench_dem(const BenchDemOptions& o) {
  dem::DemParams p;
  if (!o.params_path.empty()) p = dem::dem_params_from_json(rowfeed::load_json_file(o.params_path), o.params_path);
  p.engine = o.engine == "fast" ? dem::EngineKind::fast : dem::EngineKind::reference;
  dem::CellGeometry cell = dem::CellGeometry::for_tray(72);
  int steps = o.steps, warm = o.warm;
  if (o.peer) {
    // /work/shared/bench/dem-peers: r 0.5-1.0 mm, dt 2e-6 s, skin 0.2 mm, wall E 3.3 GPa.
    p.radius_min_mm = 0.5;
    p.radius_ratio = 2.0;
    // Untimed fill at 13 % of the Rayleigh time (as the peers' settle, 5e-6 s); the timed
    // phase runs at the peers' dt = 2e-6 s.
    p.dt_fraction_of_rayleigh = 0.13;
    p.skin_mm = 0.2;
    p.rotational_inertia_scale = 1.0;  // LIGGGHTS' spheres spin with 0.4 m r^2
    p.cell.poisson = 0.35;
    p.cell.shear_modulus_pa = 3.3e9 / (2 * 1.35);
    p.fill_fall_s = 0.125;
    p.fill_rest_s = 0.025;
    p.fill_overfill = 1.35;
    if (steps == 0) steps = 20000;
    if (warm == 0) warm = 2000;
  } else {
    if (o.particles) p.target_particles = o.particles;
    if (steps == 0) steps = 20000;
    if (warm == 0) warm = 2000;
  }
  if (steps < 1 || warm < 0) throw rowfeed::ConfigError("bench dem: --steps: expected > 0");
  dem::PackingCache cache(packing_cache_dir(o.cache_dir));
  auto t0 = Clock::now();
  auto pk = cache.get(p, cell, 1);
  std::printf("packing: %zu particles, r %.3f-%.3f mm, solid fraction %.3f (fill or cache %.1f s wall)\n",
              pk->size(), pk->r_min_mm, pk->r_max_mm, pk->solid_fraction, seconds_since(t0));
  // Resting plug, no bonds: the same timed problem as the peers' deck.
  dem::PlugSetup setup;
  setup.params = p;
  setup.packing = pk;
  dem::Engine e(p, o.peer ? 2e-6 : 0.0);
  e.set_cell(cell);
  std::vector<double> x, y, z, r;
  for (std::size_t i = 0; i < pk->size(); ++i) {
    x.push_back(pk->x_mm[i] * 1e-3);
    y.push_back(pk->y_mm[i] * 1e-3);
    z.push_back(pk->z_mm[i] * 1e-3);
    r.push_back(pk->r_mm[i] * 1e-3);
  }
  e.set_particles(x, y, z, r);
  e.start_plastically_set();  // hysteretic law: the settled plug at rest, as a pick starts it
  for (int k = 0; k < warm; ++k) e.step();
  const std::size_t builds0 = e.neighbour_builds();
  t0 = Clock::now();
  const double lc0 = thread_cpu_s();
  for (int k = 0; k < steps; ++k) e.step();
  const double loop_cpu = thread_cpu_s() - lc0;
  const double loop_s = seconds_since(t0);
  const double n = static_cast<double>(e.size());
  const double pss = n * steps / loop_s;
  const double cpp = 2.0 * static_cast<double>(e.contact_count()) / n;
  const double bpp = static_cast<double>(e.bytes_allocated()) / n;
  const double tr = dem::rayleigh_time_s(pk->r_min_mm * 1e-3, p.particle) * std::sqrt(p.inertia_scale);
  std::printf("resting plug: %d steps of %.3g s (%.4f x Rayleigh %.3g s) in %.2f s: %.3g particle-steps/s on 1 core\n",
              steps, e.dt_s(), e.dt_s() / tr, tr, loop_s, pss);
  std::printf("contacts per particle %.2f, memory %.0f bytes per particle, %zu neighbour builds, force kernels %s\n",
              cpp, bpp, e.neighbour_builds() - builds0, dem::force_kernel_isa());
  double pick_wall = 0.0, pick_cpu = 0.0;
  std::uint64_t pick_steps = 0;
  std::size_t pick_builds = 0;
  double pick_entry_speed = 0.0;
  if (!o.peer && !o.no_pick) {
    auto c = dem::hu2022_conditions(72, 34.0, 4.0);
    t0 = Clock::now();
    const double c0 = thread_cpu_s();
    const auto res = dem::run_pick(setup, c);
    pick_cpu = thread_cpu_s() - c0;
    pick_wall = seconds_since(t0);
    pick_steps = res.steps;
    pick_builds = res.neighbour_builds;
    pick_entry_speed = res.entry_max_speed_mm_s;
    std::printf("one pick (depth 34, clamp 4, %.3f s simulated, %llu steps): %.2f s wall on 1 core\n",
                res.sim_time_s, static_cast<unsigned long long>(res.steps), pick_wall);
  }
  std::printf("particle_steps_per_s=%.4g contacts_per_particle=%.3f bytes_per_particle=%.0f particles=%zu steps=%d dt=%.3g dt_over_rayleigh=%.4f loop_s=%.3f loop_cpu_s=%.3f pick_wall_s=%.3f pick_cpu_s=%.3f pick_steps=%llu pick_builds=%zu pick_entry_max_speed_mm_s=%.0f peer_problem=%d isa=%s engine=%s contact_law=%s\n",
              pss, cpp, bpp, e.size(), steps, e.dt_s(), e.dt_s() / tr, loop_s, loop_cpu, pick_wall, pick_cpu,
              static_cast<unsigned long long>(pick_steps), pick_builds, pick_entry_speed, o.peer ? 1 : 0,
              dem::force_kernel_isa(), dem::engine_name(p.engine), dem::contact_law_name(p.contact_law));
}
}  // namespace

void register_dem_commands(CLI::App& app) {
  auto o = std::make_shared<DemOptions>();
  auto* cmd = app.add_subcommand("dem", "one plug pick in the reduced DEM model (HU et al. 2022 claw path)");
  // The plug is about 44 mm tall (HU et al. 2022): the needles go 1..44 mm in and start
  // closing at most 30 mm above it; moisture 5..90 % and root binding 0.05..5 (1 = nominal)
  // keep the cohesion and bond laws inside the range they were fitted over.
  cmd->add_option("--depth", o->depth_mm, "insertion depth below the plug top, mm")->check(number_in(1.0, 44.0, "mm"));
  cmd->add_option("--clamp-start", o->clamp_start_mm, "tip depth where the needles start closing, mm")
      ->check(number_in(-30.0, 44.0, "mm"));
  cmd->add_option("--speed", o->speed_mm_s, "mean insertion speed, mm/s")
      ->check(number_in(10.0, 2000.0, "mm/s"))
      ->capture_default_str();
  cmd->add_option("--moisture", o->moisture_pct, "substrate moisture, %")
      ->check(number_in(5.0, 90.0, "%"))
      ->capture_default_str();
  cmd->add_option("--root-binding", o->root_binding, "root binding, 1 = nominal")
      ->check(number_in(0.05, 5.0))
      ->capture_default_str();
  cmd->add_option("--height", o->height_mm, "seedling height, mm")
      ->check(number_in(10.0, 200.0, "mm"))
      ->capture_default_str();
  cmd->add_option("--particles", o->particles, "target particle count (resolution knob)")
      ->check(integer_in(20, 200000));
  cmd->add_option("--tray", o->tray, "tray cells: 72, 105 or 128")
      ->check(CLI::IsMember({72, 105, 128}))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "packing and bond seed")->check(seed_value())->capture_default_str();
  cmd->add_option("--json", o->json_path, "write the outputs as JSON");
  cmd->add_option("--vtk", o->vtk_dir, "write ParaView frames (legacy VTK) into this folder");
  cmd->add_option("--params", o->params_path, "DEM parameters, JSON (keys of DemParams)");
  cmd->add_option("--cache", o->cache_dir, "packing cache folder (default: temp dir)");
  cmd->add_option("--fit-surrogate", o->fit_path, "fit the surrogate table from DEM runs, write it here");
  cmd->add_option("--compress", o->compress_mm, "virtual compression test up to this deformation, mm")
      ->check(number_in(0.1, 20.0, "mm"));
  cmd->add_option("--threads", o->threads, "worker threads for --fit-surrogate and --validate (0 = all cores)")
      ->check(integer_in(0, 256));
  cmd->add_option("--replay", o->replay_path, "run a pick recorded by cycletest --picks (JSONL) again");
  cmd->add_option("--pick", o->replay_pick, "--replay: which record, 1 = the first line")
      ->check(integer_in(1, 100000000))
      ->capture_default_str();
  cmd->add_option("--check-surrogate", o->check_path,
                  "compare a surrogate table with the picks a cycletest --picks file recorded");
  cmd->add_option("--table", o->table_path, "--check-surrogate: the table (default: data/surrogate_72.json)");
  cmd->add_flag("--machine-paths", o->machine_paths,
                "--fit-surrogate: on the machine's own needle paths (the 72-cell recipe, depth and clamp start varied)");
  cmd->add_option("--rate", o->rate_per_min, "--fit-surrogate --machine-paths: picks per minute of the paths")
      ->check(number_in(0.5, 120.0, "/min"))
      ->capture_default_str();
  cmd->add_option("--variants", o->variants, "--fit-surrogate: DEM runs per node (packings and bond draws), averaged")
      ->check(integer_in(1, 100));
  cmd->add_flag("--validate", o->validate,
                "run the validation set through the reference and the fast engine, compare (exit 1 if they disagree)");
  cmd->add_flag("--small", o->small, "--validate: the small set (8 picks, the test's)");
  cmd->add_flag("!--no-progress", o->progress, "--validate, --fit-surrogate: no progress bar");
  cmd->add_option("--engine", o->engine, "force kernels: reference (double, sessions 1-5) or fast (float kernels)")
      ->check(CLI::IsMember({"reference", "fast"}));
  add_common_options(*cmd, o->common);
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    run_dem(*o);
  });
}

void register_bench_dem(CLI::App& bench) {
  auto o = std::make_shared<BenchDemOptions>();
  auto* cmd = bench.add_subcommand("dem", "DEM particle-steps per second per core, contacts, memory, pick wall time");
  cmd->add_flag("--peer-problem", o->peer, "the LIGGGHTS peer problem: r 0.5-1.0 mm, dt 2e-6 s, ~11,600 particles");
  cmd->add_option("--steps", o->steps, "timed steps (default 20000)")->check(integer_in(1, 100000000));
  cmd->add_option("--warm", o->warm, "untimed warm-up steps (default 2000)")->check(integer_in(0, 100000000));
  cmd->add_option("--particles", o->particles, "target particle count of the default plug")
      ->check(integer_in(20, 200000));
  cmd->add_option("--cache", o->cache_dir, "packing cache folder (default: temp dir)");
  cmd->add_flag("--no-pick", o->no_pick, "skip the one-pick wall time");
  cmd->add_option("--params", o->params_path, "DEM parameters, JSON (keys of DemParams; --engine still applies)");
  cmd->add_option("--engine", o->engine, "force kernels: reference (double) or fast (float kernels)")
      ->check(CLI::IsMember({"reference", "fast"}))
      ->capture_default_str();
  cmd->callback([o] { bench_dem(*o); });
}

}  // namespace rowfeed::tools
