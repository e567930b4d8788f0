#pragma once
/// \file `rowfeed sweep` and `rowfeed merge`: parameter studies. A design (TIAN 2023's L9(3^4)
/// orthogonal test, a full factorial, one-factor-at-a-time sweeps as in TIAN 2023 Fig. 11 or
/// HU 2022 Figs. 16-21, or Monte-Carlo draws) names factors from one checked table of
/// parameters; each run is one rig::run_cycle_test (the cycle-test study) or one DEM pick on
/// HU 2022's claw path (the pick study). Runs are numbered, and run k is design
/// point k / seeds with replicate k % seeds, seed base_seed + replicate (every point sees the
/// same seeds: common random numbers, so differences between points come from the factors).
/// A shard is a contiguous block of run numbers; its part file ends with a trailer line
/// naming the design digest, the shard and a checksum of its runs, so a half-written part is
/// told from a finished one. The report (JSON) is a function of the design and the runs
/// only: a merge of the parts is byte for byte the unsharded result.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "rig/cycle_test.hpp"
#include "rig/rig.hpp"
#include "sequences/recipe.hpp"
#include "tools/reports/doe.hpp"
#include "tools/reports/seed_study.hpp"
#include "tools/reports/stats.hpp"

namespace rowfeed::tools::sweep {

/// What one run of a study is.
enum class Study {
  cycle_test,  ///< a cycle test of the machine (firmware, plant, the --plug model): S1-S3, S %
  dem_pick,    ///< one DEM pick of a plug on HU 2022's claw path (plant::dem::run_pick)
};
/// "cycletest", "pick".
const char* to_string(Study s);
/// Throws ConfigError naming --study.
Study parse_study(const std::string& text);

/// One figure of a run that a study's analysis (range analysis, ANOVA, main effects) can take
/// as its response.
struct Response {
  std::string name;  ///< e.g. "force_p90_n"
  std::string unit;
  bool higher_is_better = true;  ///< decides the "best" level of a range analysis
  std::string about;
};
/// The responses of a study (the cycle test: success_pct only).
const std::vector<Response>& responses(Study s);
/// Throws ConfigError naming the study's responses.
const Response& response(Study s, const std::string& name);

/// The conditions of one DEM pick on HU 2022's path (its Table 3 claw; SPEC §3). Defaults:
/// HU 2022's best condition, depth 34 mm with the needles closing from 4 mm, entering at its
/// mean 280 mm/s, a nominal seedling at 40 % moisture (as `rowfeed dem`).
struct PickConditions {
  double depth_mm = 34.0;
  double clamp_start_mm = 4.0;
  double speed_mm_s = 280.0;
  double moisture_pct = 40.0;
  double root_binding = 1.0;
  double height_mm = 50.0;
};

/// What one run is built from: a copy of the configuration folder, the cycle test's options,
/// the rate, and the edits to the recipe (applied in the parameter table's order); a pick
/// study's conditions; DemParams keys the dem.* parameters set (JSON, merged over the
/// defaults; the cycle test with --plug dem passes them to its plug model).
struct RunSetup {
  rig::ConfigFolder config;
  rig::CycleTestOptions test;
  double rate_per_min = 24.0;
  std::vector<std::function<void(sequences::Recipe&)>> recipe_edits;
  PickConditions pick;
  nlohmann::json dem_params = nlohmann::json::object();
};

/// A parameter a factor may vary, by name, with its unit and the range its configuration
/// reader accepts.
struct Parameter {
  std::string name;   ///< e.g. "recipe.insertion_depth_mm"
  std::string unit;   ///< e.g. "mm" ("" for ratios)
  double min = 0, max = 0;
  std::vector<double> allowed;  ///< only these values (tray.cells); empty: any in [min, max]
  std::string about;
  std::function<void(RunSetup&, double)> apply;
  /// The studies it means something in (a pick has no recipe or rate; a cycle test no
  /// pick.* conditions).
  bool in_cycle_test = true, in_pick = false;
  bool integer = false;  ///< whole numbers only (dem.target_particles)
  /// "" or why `value` is refused (names the parameter, the value and the range).
  std::string check(double value) const;
};

/// Every parameter a factor can name, in the order they are applied.
const std::vector<Parameter>& parameters();
/// Throws ConfigError naming the unknown name and the nearest known one.
const Parameter& parameter(const std::string& name);

struct Factor {
  std::string name;            ///< a parameters() name
  std::vector<double> levels;  ///< level designs
  bool uniform = false;        ///< Monte-Carlo: uniform on [lo, hi]
  double lo = 0, hi = 0;
};
/// "NAME=V1,V2,…" or "NAME=uniform:LO:HI"; every value checked against the parameter's
/// range. Throws ConfigError naming the factor.
Factor parse_factor(const std::string& text);
/// "NAME=V" (a fixed setting of every run, --set).
std::pair<std::string, double> parse_setting(const std::string& text);

/// hu2022: HU 2022's depth x clamp-start study (Figs. 16-21), a one-factor-at-a-time design of
/// DEM picks: depth 32/34/36 mm with clamp start 4 mm, clamp start 2/4/6 mm at depth 34 mm.
enum class Kind { l9, factorial, single, montecarlo, hu2022 };
const char* to_string(Kind k);
/// "L9", "factorial", "single", "montecarlo", "hu2022"; throws ConfigError.
Kind parse_kind(const std::string& text);

struct DesignRequest {
  Kind kind = Kind::factorial;
  Study study = Study::cycle_test;  ///< hu2022: always the pick study
  std::string response = "success_pct";  ///< a responses(study) name
  std::vector<Factor> factors;  ///< L9: empty for TIAN 2023's four factors, or 1-4 of 3 levels
  /// Applied to every run; in a single-factor design a factor's value while another is swept.
  std::vector<std::pair<std::string, double>> fixed;
  int seeds = 1;
  std::uint64_t base_seed = 1;
  int tray_cells = 72, trays = 2;
  double rate_per_min = 24.0;  ///< picks/min (TIAN 2023 does not give its rate; 24 is the recipes')
  std::string plug = "analytic";
  int mc_runs = 0;  ///< Monte-Carlo: design points
  std::string config_digest;  ///< of the configuration folder's files (config_digest())
};

/// The design points and everything that decides the runs. Built by make_design only.
struct Design {
  DesignRequest request;
  /// Per point, per factor: the level (0-based) or -1 (single: at its base; Monte-Carlo).
  doe::LevelTable levels;
  /// Per point, per factor: the value set, or nullopt (the configuration's own value).
  std::vector<std::vector<std::optional<double>>> values;
  int points() const { return static_cast<int>(values.size()); }
  int runs() const { return points() * request.seeds; }
  std::uint64_t seed_of(int run) const { return request.base_seed + static_cast<std::uint64_t>(run % request.seeds); }
  /// Everything that decides the runs, as JSON (the part files and the report carry it).
  nlohmann::json identity() const;
  /// 16 hex digits: FNV-1a 64 of identity().dump().
  std::string digest() const;
};

/// Checks the request (factor count and levels for the kind, duplicate factors, ranges) and
/// draws the Monte-Carlo points (point p's values from Random::derive(base_seed ^ "MC", p)).
/// Throws ConfigError with one line naming what is wrong.
Design make_design(const DesignRequest& r);
/// The design a part file or report carries. Throws ConfigError.
Design design_from_identity(const nlohmann::json& identity);

/// FNV-1a 64 over the regular files of a configuration folder (relative names and bytes,
/// sorted by name), 16 hex digits.
std::string config_digest(const std::string& dir);

/// The setup of one point (checked: a recipe the parameters break, e.g. a push-rod stroke
/// over 50 mm, throws ConfigError naming the factors).
RunSetup setup_for(const rig::ConfigFolder& config, const Design& d, int point);
/// Checks every point's setup before anything runs.
void check_design(const rig::ConfigFolder& config, const Design& d);

/// What a DEM pick gives (plant::dem::PickResult, in the sweep's units).
struct PickFigures {
  bool lifted = false, broken = false, released = false;
  double mass_lost_pct = 0;      ///< plug mass not in the lifted main cluster, %
  double pull_out_n = 0;         ///< peak upward force of the needles while lifting, N
  double grip_n = 0;             ///< mean horizontal squeeze of one finger at grip, N
  double bonds_broken_pct = 0;   ///< root bonds broken of those made, %
  double force_p90_n = 0;        ///< inter-particle normal force at grip, 90th percentile, N
  double overlap_p90_mm = 0;     ///< inter-particle overlap at grip, 90th percentile, mm
  /// The figure a Response names (not success_pct); throws std::out_of_range.
  double get(const std::string& name) const;
};

/// One run's outcome: its place in the design and the figures a seed study keeps of a run
/// (seed, alarm, seedlings, S1-S3, S % over the seedlings present), with the cells picked. A
/// pick is one seedling: S1 not lifted, S2 broken, S3 lifted whole but still on the needles
/// when the drop phase ended; and its figures in `pick`.
struct RunRecord {
  int run = 0, point = 0, replicate = 0;
  SeedRun result;
  int cells = 0;
  double achieved_rate_per_min = 0;
  std::optional<PickFigures> pick;
};
/// The run's value of the design's response.
double response_value(const Design& d, const RunRecord& r);
/// The run's value of a responses() name (success_pct, or a pick figure).
double response_value(const RunRecord& r, const std::string& response);
nlohmann::json to_json(const RunRecord& r);
RunRecord run_from_json(const nlohmann::json& j);

/// (runs done, runs to do)
using Progress = std::function<void(int done, int total)>;
/// Runs [first, last) with `jobs` threads; the records are in run order whatever `jobs` is.
std::vector<RunRecord> run_range(const rig::ConfigFolder& config, const Design& d, int first, int last, int jobs,
                                 const Progress& progress = {});

/// Shard i of n (1-based): runs [floor((i-1)·R/n), floor(i·R/n)).
std::pair<int, int> shard_runs(const Design& d, int shard, int shards);
/// "I/N" with 1 <= I <= N <= 10000; throws ConfigError naming --shard.
std::pair<int, int> parse_shard(const std::string& text);

/// A part file's text: the JSON (design, shard, runs) and a trailer line
/// "#rowfeed-sweep-part DIGEST I/N RUNS CHECKSUM".
std::string part_text(const Design& d, int shard, int shards, const std::vector<RunRecord>& runs);
struct Part {
  Design design;
  int shard = 0, shards = 0;
  std::vector<RunRecord> runs;
};
/// A complete part, or nullopt with `why` (missing, truncated, trailer or checksum wrong).
std::optional<Part> read_part(const std::string& path, std::string* why);
/// The part file's name for a shard: sweep-DIGEST-part-I-of-N.json.
std::string part_name(const Design& d, int shard, int shards);

/// Parts put back together: throws ConfigError (one line) on parts of different designs,
/// different shard counts, a missing or duplicate shard.
std::vector<RunRecord> merge_parts(const std::vector<Part>& parts, const std::vector<std::string>& names,
                                   Design* design);

// ---- the report -------------------------------------------------------------------------

/// One design point over its seeds (completed runs only in the means and counts).
struct PointSummary {
  int completed = 0, alarmed = 0;
  int cells = 0, seedlings = 0, s1 = 0, s2 = 0, s3 = 0;  ///< pooled over completed runs
  double mean_s_pct = 0;       ///< mean over completed runs of S %
  stats::Interval s_ci{0, 1};  ///< 95 % Wilson interval of the pooled S, %
  /// The response per completed replicate, in replicate order (the cycle test: S %).
  std::vector<double> y_by_replicate;
  double mean_y = 0;  ///< their mean
  /// Pick study: every responses() figure's mean with its 95 % t interval over the seeds.
  std::vector<doe::MeanCi> figures;
};

/// A value with its 95 % interval half-width (absent: one seed only, or nothing to vary).
struct Estimate {
  double value = 0;
  std::optional<double> half_width;
};

/// One level of one factor: the mean S % of its runs with a Student-t interval over them.
struct LevelEffect {
  double value = 0;  ///< the level's parameter value (Monte-Carlo: the bin's centre)
  int runs = 0;
  doe::MeanCi y;  ///< of the response
};

struct Report {
  Design design;
  std::vector<RunRecord> runs;
  std::vector<PointSummary> points;
  int alarmed = 0;
  /// Range analysis and ANOVA (L9, factorial): on every completed run; absent when a run
  /// stopped on an alarm (the sweep then fails, exit 3) or for single/Monte-Carlo designs.
  std::optional<std::vector<doe::RangeRow>> ranges;
  /// K_i and R with 95 % intervals from the per-seed analyses (seeds >= 2).
  std::vector<std::vector<Estimate>> k_ci;
  std::vector<Estimate> range_ci;
  std::optional<doe::Anova> anova;
  /// Main effect of each factor: per level (single, factorial, L9) or per bin (Monte-Carlo).
  std::vector<std::vector<LevelEffect>> effects;
  /// single: each factor's own one-way ANOVA over its sweep (F needs seeds >= 2).
  std::vector<std::optional<doe::Anova>> single_anova;
};
Report make_report(const Design& d, std::vector<RunRecord> runs);
nlohmann::json to_json(const Report& r);
/// One row per run: run, point, replicate, seed, factor values, counts, S %, alarm.
std::string to_csv(const Report& r);
/// The tables for people (with TIAN 2023's Tables 3-5 beside an L9 of its own factors).
std::string format_report(const Report& r);
/// One SVG per factor: its main effect with 95 % intervals; (factor name, SVG text).
std::vector<std::pair<std::string, std::string>> effect_svgs(const Report& r);

/// TIAN 2023 Table 3: the seedlings fed successfully in its nine L9 runs (two trays a run,
/// so of 144, 210 or 256 cells) and the success rate η % it prints (successes over cells).
inline constexpr int kTian2023Table3Fed[9] = {115, 129, 126, 189, 176, 193, 239, 233, 216};
inline constexpr int kTian2023Table3Cells[9] = {144, 144, 144, 210, 210, 210, 256, 256, 256};
inline constexpr double kTian2023Table3[9] = {79.86, 89.58, 87.50, 90.00, 83.81, 91.90, 93.36, 91.02, 84.38};
/// TIAN 2023 Table 4 as printed: K1-K3 and the range R of A (tray), B (moisture), C (height),
/// D (depth). C's K3 is printed as 263.78 (B's K3 again); Table 3 gives 263.96.
inline constexpr double kTian2023Table4K[4][3] = {
    {256.94, 265.71, 268.75}, {263.22, 264.41, 263.78}, {262.78, 264.67, 263.78}, {248.05, 274.85, 268.52}};
inline constexpr double kTian2023Table4R[4] = {11.81, 1.19, 1.89, 26.80};
/// TIAN 2023 Table 5 as printed: SS, df 2 each, MS, F (B is the error term: no F; 0 here).
inline constexpr double kTian2023Table5SS[4] = {25.06, 0.24, 0.61, 130.83};
inline constexpr double kTian2023Table5MS[4] = {12.52, 0.12, 0.30, 65.41};
inline constexpr double kTian2023Table5F[4] = {106.40, 0.0, 2.57, 555.56};
inline constexpr double kTian2023Table5Total = 156.74;

/// Writes what was asked (each whole or not at all; WriteError on failure): the report as
/// JSON, the runs as CSV, and one SVG per factor into svg_dir (main-effect-FACTOR.svg).
void write_outputs(const Report& r, const std::string& json_file, const std::string& csv_file,
                   const std::string& svg_dir);
/// Refuses (WriteError) outputs that could not be written, before any run.
void check_outputs(const std::string& json_file, const std::string& csv_file, const std::string& svg_dir);

}  // namespace rowfeed::tools::sweep
