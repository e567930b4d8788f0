#pragma once
/// \file `rowfeed cycletest --seeds N`: the cycle test at every rate for N seeds, runs that
/// stopped on an alarm kept apart, and the completed runs pooled per rate with 95 % Wilson
/// intervals beside the field trial of HU et al. 2022 (Table 7), each difference tested with
/// Fisher's exact test.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "rig/cycle_test.hpp"
#include "tools/reports/stats.hpp"

namespace rowfeed::tools {

/// One group of HU et al. 2022 Table 7 (72-cell cucumber, two trays, 6 claws).
struct TrialRow {
  double rate_per_min;
  int cells, seedlings, s1, s2, s3;
  double s_pct;
};
inline constexpr TrialRow kTrialTable7[] = {{16, 144, 138, 0, 1, 0, 99.28},
                                            {20, 144, 140, 1, 0, 2, 97.86},
                                            {24, 144, 141, 1, 0, 4, 96.45}};
inline constexpr const char* kTrialSource = "HU et al. 2022 Table 7";

/// The trial's group at this rate, or nullopt (another rate, or a tray that is not 72-cell).
std::optional<TrialRow> trial_row(int tray_cells, double rate_per_min);

/// The figures compared: S1 not picked, S2 broken plug, S3 missed the cup, S success.
enum Figure : std::size_t { kS1 = 0, kS2, kS3, kS, kFigures };
inline constexpr const char* kFigureNames[kFigures] = {"S1", "S2", "S3", "S"};

/// count of n with its fraction and 95 % Wilson interval.
struct Proportion {
  int count = 0, n = 0;
  double fraction = 0;  ///< count / n; 0 when n = 0
  stats::Interval ci{0, 1};
};
Proportion proportion(int count, int n);

/// One seed at one rate.
struct SeedRun {
  std::uint64_t seed = 0;
  double rate_per_min = 0;
  std::optional<std::string> alarm;  ///< the rig::RateResult's alarm text; set: the run stopped
  int seedlings = 0, pick_failures = 0, broken = 0, drop_failures = 0, late_cycles = 0;
  double success_pct = 0;
  bool completed() const { return !alarm; }
  /// The alarm's name (its text up to the first ':'), "" for a completed run.
  std::string alarm_name() const;
};
SeedRun seed_run(std::uint64_t seed, const rig::RateResult& r);

/// Everything reported for one rate. Means and pooled figures are over completed runs only.
struct RateStudy {
  double rate_per_min = 0;
  int runs = 0, completed = 0, late_runs = 0;
  /// Alarmed runs by alarm name (in order of first appearance): name and seeds.
  std::vector<std::pair<std::string, std::vector<std::uint64_t>>> alarms;
  std::optional<double> mean_success_pct, min_success_pct;  ///< nullopt: no completed run
  double s1_per_run = 0, s2_per_run = 0, s3_per_run = 0;
  int seedlings = 0;
  std::array<Proportion, kFigures> pooled;
  std::optional<TrialRow> trial;
  std::array<Proportion, kFigures> trial_figures;  ///< only with `trial`
  /// Fisher's exact p of pooled vs trial per figure; only with `trial` and completed runs.
  std::array<std::optional<double>, kFigures> p_value;
  int alarmed() const { return runs - completed; }
  bool significant(std::size_t figure) const { return p_value[figure] && *p_value[figure] < 0.05; }
};

/// Pools the runs of one rate (runs at other rates are ignored).
RateStudy pool_rate(double rate_per_min, const std::vector<SeedRun>& runs, int tray_cells);

struct SeedStudy {
  int tray_cells = 72, trays = 2, seeds = 0;
  std::uint64_t first_seed = 1;
  std::string plug;
  std::vector<SeedRun> runs;     ///< rate by rate, seed by seed
  std::vector<RateStudy> rates;  ///< in the order asked
  int alarmed() const;
  int total_runs() const { return static_cast<int>(runs.size()); }
};

/// (runs done, runs in all, the rate and seed about to run or just run)
using StudyProgress = std::function<void(int done, int total, double rate_per_min, std::uint64_t seed)>;

/// Runs base at every rate for seeds base.seed, base.seed + 1, …, base.seed + seeds - 1 and
/// pools them. An alarmed run is recorded, not thrown. Sim runs without callbacks or the DEM
/// go side by side on `threads` threads (0: one per core); the study is the same bits on any.
SeedStudy run_seeds(const rig::ConfigFolder& config, const rig::CycleTestOptions& base, const std::vector<double>& rates,
                    int seeds, const StudyProgress& progress = {}, unsigned threads = 0);

/// The report for people: per-rate means, the pooled table beside the trial, which
/// differences are significant, and the alarmed runs.
std::string format_seed_study(const SeedStudy& s);

/// The machine-readable report (cycletest --seeds --json).
nlohmann::json to_json(const SeedStudy& s);

}  // namespace rowfeed::tools
