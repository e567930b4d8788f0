// `rowfeed dem --validate [--small]`: a fixed set of picks through the reference engine
// (double precision, sessions 1-5) and the fast one, each output's mean +- standard error for
// both and their difference, judged against the reference's own seed-to-seed standard error.
#include "cmd_dem_validate.hpp"
#include "progress_bar.hpp"

#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/config_error.hpp"
#include "common/parallel_for.hpp"
#include "plant/dem/dem_plug_model.hpp"
#include "rig/cycle_test.hpp"
#include "tools/reports/atomic_file.hpp"

namespace rowfeed::tools {

namespace {
namespace dem = rowfeed::plant::dem;
using Clock = std::chrono::steady_clock;

struct Case {
  std::string group;
  plant::PickConditions conditions;
  dem::PlugSetup setup;  // engine set per run
};

// The outputs the harness judges, one value per pick.
constexpr int kOutputs = 6;
constexpr const char* kOutputName[kOutputs] = {"mass lost", "pull-out N", "grip N", "bonds broken %",
                                               "lifted", "broken"};
constexpr bool kProportion[kOutputs] = {false, false, false, false, true, true};

std::array<double, kOutputs> outputs_of(const dem::PickResult& r) {
  return {r.mass_lost_fraction, r.pull_out_force_n, r.grip_force_n,
          r.root_bonds_total > 0 ? 100.0 * r.root_bonds_broken / r.root_bonds_total : 0.0,
          r.lifted ? 1.0 : 0.0, r.broken ? 1.0 : 0.0};
}

struct MeanSe {
  double mean = 0.0, se = 0.0;
};

MeanSe mean_se(const std::vector<double>& v) {
  MeanSe m;
  if (v.empty()) return m;
  for (double a : v) m.mean += a;
  m.mean /= static_cast<double>(v.size());
  if (v.size() < 2) return m;
  double ss = 0.0;
  for (double a : v) ss += (a - m.mean) * (a - m.mean);
  m.se = std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
  return m;
}

// Student's t at two-sided 99 % (0.995 quantile) for df = 1..30 (df >= 1); the normal's beyond.
double t_99(std::size_t df) {
  static constexpr double kT[30] = {63.657, 9.925, 5.841, 4.604, 4.032, 3.707, 3.499, 3.355, 3.250, 3.169,
                                    3.106,  3.055, 3.012, 2.977, 2.947, 2.921, 2.898, 2.878, 2.861, 2.845,
                                    2.831,  2.819, 2.807, 2.797, 2.787, 2.779, 2.771, 2.763, 2.756, 2.750};
  return df <= 30 ? kT[df - 1] : 2.576;
}

// CPU seconds of the calling thread: on a machine shared with other jobs, a fairer measure
// of a pick's cost than its wall time.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}


// HU et al. 2022's five conditions (depth, clamp start) on its path, seeds 1..n: the packing
// and the bond draw of `rowfeed dem --seed S` (the Validation table of docs/dem.md).
void add_hu_cases(std::vector<Case>& cases, const dem::DemParams& params, dem::PackingCache& cache,
                  const std::vector<std::pair<double, double>>& conditions, int seeds) {
  const dem::CellGeometry cell = dem::CellGeometry::for_tray(72);
  for (auto [depth, clamp] : conditions)
    for (int s = 1; s <= seeds; ++s) {
      Case c;
      char g[64];
      std::snprintf(g, sizeof g, "HU depth %g clamp %g", depth, clamp);
      c.group = g;
      c.conditions = dem::hu2022_conditions(72, depth, clamp);
      c.setup.params = params;
      c.setup.packing = cache.get(params, cell, static_cast<std::uint64_t>(s));
      c.setup.seedling.moisture_pct = 40.0;
      c.setup.seedling.root_binding = 1.0;
      c.setup.seedling.height_mm = 50.0;
      c.setup.seedling.seed = static_cast<std::uint64_t>(s);
      cases.push_back(std::move(c));
    }
}

// The machine's own picks: one 72-cell tray at the rate with the analytic plug (the machine's
// motion does not depend on the plug model), the first `picks` seedlings' recorded paths, on
// the packing and bonds the cycle test's DEM model gives those cells.
void add_machine_cases(std::vector<Case>& cases, const dem::DemParams& params, const std::string& cache_dir,
                       const rig::ConfigFolder& config, double rate, int picks) {
  rig::CycleTestOptions t;
  t.trays = 1;
  std::vector<plant::PickRecord> recs;
  t.on_pick = [&recs, picks](const plant::PickRecord& r) {
    if (r.seedling.present && static_cast<int>(recs.size()) < picks) recs.push_back(r);
  };
  const rig::RateResult res = rig::run_cycle_test(config, t, rate);
  if (res.alarm || static_cast<int>(recs.size()) < picks)
    throw rowfeed::ConfigError("dem: --validate: the machine run at " + std::to_string(rate) +
                               "/min gave too few picks (" + res.alarm.value_or("no alarm") + ")");
  dem::DemModelOptions mo;
  mo.params = params;
  mo.cache_dir = cache_dir;
  dem::DemPlugModel model(mo);
  char g[64];
  std::snprintf(g, sizeof g, "machine %g/min", rate);
  for (const auto& r : recs) {
    Case c;
    c.group = g;
    c.conditions = r.conditions;
    c.setup = model.setup_for(r.conditions, r.seedling);
    cases.push_back(std::move(c));
  }
}
}  // namespace

void run_dem_validate(const ValidateOptions& o) {
  if (!o.json_path.empty()) check_writable(o.json_path);
  dem::DemParams params = o.params;
  params.drop_open_s = 0.0;  // the judged outputs are the pick's; the drop adds none
  const auto t_setup = Clock::now();
  dem::PackingCache cache(o.cache_dir);
  std::vector<Case> cases;
  const rig::ConfigFolder config = config_folder(o.common);
  if (o.small) {
    add_hu_cases(cases, params, cache, {{34.0, 4.0}}, 4);
    add_machine_cases(cases, params, o.cache_dir, config, 24.0, 4);
  } else {
    add_hu_cases(cases, params, cache, {{32.0, 4.0}, {34.0, 4.0}, {36.0, 4.0}, {34.0, 2.0}, {34.0, 6.0}}, 6);
    for (double rate : {16.0, 20.0, 24.0}) add_machine_cases(cases, params, o.cache_dir, config, rate, 6);
  }
  const dem::EngineKind kinds[2] = {dem::EngineKind::reference, dem::EngineKind::fast};
  const std::size_t jobs = 2 * cases.size();
  std::vector<dem::PickResult> results(jobs);
  std::vector<double> wall(jobs, 0.0), cpu(jobs, 0.0);
  const ProgressBar bar(o.progress, "picks");
  std::mutex mu;
  std::size_t done = 0;
  // Reference and fast of one case run next to each other, so both see the machine's same minutes.
  parallel_for(jobs, o.threads, [&](std::size_t k) {
    dem::PlugSetup s = cases[k / 2].setup;
    s.params.engine = kinds[k % 2];
    const auto tp = Clock::now();
    const double cp = thread_cpu_s();
    results[k] = dem::run_pick(s, cases[k / 2].conditions);
    cpu[k] = thread_cpu_s() - cp;
    wall[k] = std::chrono::duration<double>(Clock::now() - tp).count();
    std::lock_guard<std::mutex> lock(mu);
    bar.show(++done, jobs);
  });
  const double total_s = std::chrono::duration<double>(Clock::now() - t_setup).count();

  // Groups in order of first appearance, then all picks.
  std::vector<std::string> groups;
  for (const auto& c : cases)
    if (std::find(groups.begin(), groups.end(), c.group) == groups.end()) groups.push_back(c.group);
  const int particles = cases.empty() ? 0 : results[0].particles;
  std::printf("validation harness (%s set): %zu picks x 2 engines, %d particles (first pick), no drop phase\n",
              o.small ? "small" : "full", cases.size(), particles);
  // The full set is judged as issue #17 asks: the fast engine within the reference's own
  // seed-to-seed standard error. The small set (a CTest test) is too small for that: the two
  // engines' picks of one case part chaotically, so their means over 8 picks are two
  // realisations, and two realisations differ by more than one standard error about half the
  // time (|N(0, 2)| > 1: 48 %). It is judged on the cases' paired differences instead: no
  // systematic difference at the 1 % level (|mean| <= t(0.995, n - 1) x their standard error).
  if (o.small)
    std::printf("pass: the mean of the picks' paired differences fast - reference within t(0.995, n-1) x its standard "
                "error over all picks (lifted, broken: or one pick in N)\n\n");
  else
    std::printf("pass: |fast - reference| <= the reference's standard error over all picks (lifted, broken: or one pick in N)\n\n");
  std::printf("%-26s %-15s %21s %21s %10s %s\n", "group", "output", "reference", "fast", "fast-ref",
              o.small ? "paired" : "within se");
  nlohmann::json jout;
  jout["set"] = o.small ? "small" : "full";
  jout["rule"] = o.small ? "paired differences within t(0.995, n-1) x their standard error"
                         : "within the reference's standard error";
  bool pass = true;
  auto report = [&](const std::string& name, const std::vector<std::size_t>& idx, bool gate) {
    nlohmann::json jg;
    for (int q = 0; q < kOutputs; ++q) {
      std::vector<double> ref, fast, paired;
      for (std::size_t c : idx) {
        ref.push_back(outputs_of(results[2 * c])[static_cast<std::size_t>(q)]);
        fast.push_back(outputs_of(results[2 * c + 1])[static_cast<std::size_t>(q)]);
        paired.push_back(fast.back() - ref.back());
      }
      const MeanSe a = mean_se(ref), b = mean_se(fast), d = mean_se(paired);
      const double diff = b.mean - a.mean;
      // One pick has no paired scatter to judge by (t is infinite there): no bound.
      const double bound = !o.small ? a.se
                           : idx.size() > 1 ? t_99(idx.size() - 1) * d.se
                                            : std::numeric_limits<double>::infinity();
      const double tol = kProportion[q] ? std::max(bound, 1.0 / static_cast<double>(idx.size())) : bound;
      // Rounding slack: equal means are within even a zero standard error.
      const bool ok = std::fabs(diff) <= tol + 1e-12 * std::max(1.0, std::fabs(a.mean));
      if (gate && !ok) pass = false;
      char ra[40], fb[40];
      std::snprintf(ra, sizeof ra, "%.4g +- %.2g", a.mean, a.se);
      std::snprintf(fb, sizeof fb, "%.4g +- %.2g", b.mean, b.se);
      std::printf("%-26s %-15s %21s %21s %+10.3g %s\n", q == 0 ? name.c_str() : "", kOutputName[q], ra, fb, diff,
                  ok ? "yes" : (gate ? "NO" : "no"));
      jg[kOutputName[q]] = {{"reference_mean", a.mean}, {"reference_se", a.se}, {"fast_mean", b.mean},
                            {"fast_se", b.se}, {"difference", diff}, {"paired_se", d.se}, {"bound", tol},
                            {"within", ok}};
    }
    jg["picks"] = idx.size();
    jout["groups"][name] = jg;
  };
  std::vector<std::size_t> all;
  for (const auto& g : groups) {
    std::vector<std::size_t> idx;
    for (std::size_t c = 0; c < cases.size(); ++c)
      if (cases[c].group == g) idx.push_back(c);
    all.insert(all.end(), idx.begin(), idx.end());
    report(g + " (" + std::to_string(idx.size()) + ")", idx, false);
  }
  report("all (" + std::to_string(all.size()) + " picks)", all, true);
  double wall_ref = 0.0, wall_fast = 0.0, cpu_ref = 0.0, cpu_fast = 0.0;
  std::uint64_t builds_ref = 0, builds_fast = 0;
  std::vector<double> cpu_ratio;  // per case: reference CPU / fast CPU
  for (std::size_t k = 0; k < jobs; ++k) {
    (k % 2 ? wall_fast : wall_ref) += wall[k];
    (k % 2 ? cpu_fast : cpu_ref) += cpu[k];
    (k % 2 ? builds_fast : builds_ref) += results[k].neighbour_builds;
    if (k % 2 && cpu[k] > 0) cpu_ratio.push_back(cpu[k - 1] / cpu[k]);
  }
  std::sort(cpu_ratio.begin(), cpu_ratio.end());
  const double median_ratio = cpu_ratio.empty() ? 0.0 : cpu_ratio[cpu_ratio.size() / 2];
  std::printf("\npick cost summed over the picks: reference %.1f CPU-s (%.1f s wall), fast %.1f CPU-s (%.1f s wall);\n"
              "reference / fast CPU per case: median %.2f; neighbour builds %llu / %llu\n",
              cpu_ref, wall_ref, cpu_fast, wall_fast, median_ratio,
              static_cast<unsigned long long>(builds_ref), static_cast<unsigned long long>(builds_fast));
  std::printf("%.1f s wall in all; verdict: %s\n", total_s, pass ? "PASS" : "FAIL");
  jout["pass"] = pass;
  jout["wall_s"] = {{"reference", wall_ref}, {"fast", wall_fast}, {"total", total_s}};
  jout["cpu_s"] = {{"reference", cpu_ref}, {"fast", cpu_fast}, {"median_case_ratio", median_ratio}};
  if (!o.json_path.empty()) write_file_atomic(o.json_path, jout.dump(2) + "\n");
  if (!pass) throw CLI::RuntimeError(1);
}

}  // namespace rowfeed::tools
