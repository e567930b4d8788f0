#pragma once
/// \file PlugModel implementations backed by particles: "dem" (a DEM run per cell) and
/// "surrogate" (a response table fitted from DEM runs, data/surrogate_72.json).
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/dem/pick.hpp"
#include "plant/plug_model.hpp"
#include "plant/plug_registry.hpp"

namespace rowfeed::plant::dem {

struct DemModelOptions {
  DemParams params{};
  std::string cache_dir;      ///< packing files; empty = memory only
  int packing_variants = 4;   ///< distinct packings per tray; cell uses seedling.seed % this
  unsigned threads = 0;       ///< pick_row workers; 0 = std::thread::hardware_concurrency()
};

class DemPlugModel : public plant::PlugModel {
 public:
  explicit DemPlugModel(DemModelOptions options = {});
  std::string name() const override { return "dem"; }
  plant::PickOutcome pick(const plant::PickConditions& conditions,
                          const plant::Seedling& seedling) override;
  /// The row's cells in parallel; identical to sequential pick() calls for any thread count.
  std::vector<plant::PickOutcome> pick_row(std::span<const plant::PickConditions> conditions,
                                           std::span<const plant::Seedling> seedlings) override;
  /// The full DEM result of one cell.
  PickResult pick_detailed(const plant::PickConditions& conditions, const plant::Seedling& seedling);
  PlugSetup setup_for(const plant::PickConditions& conditions, const plant::Seedling& seedling);
  static plant::PickOutcome to_outcome(const PickResult& r);
  const DemModelOptions& options() const { return options_; }

 private:
  DemModelOptions options_;
  std::shared_ptr<PackingCache> cache_;
};

/// Axes of the surrogate table, in this order: insertion depth mm, clamp start mm,
/// insertion speed mm/s, moisture %, root binding.
constexpr int kSurrogateAxes = 5;

/// A response table over the five axes; values interpolated multilinearly (clamped at the
/// edges). Outputs per node: probability lifted, probability broken, mass lost fraction,
/// pull-out force N, root damage fraction.
struct SurrogateTable {
  std::array<std::vector<double>, kSurrogateAxes> axes;
  std::vector<std::array<double, 5>> values;  ///< row-major over axes (last axis fastest)
  nlohmann::json to_json() const;
  static SurrogateTable from_json(const nlohmann::json& j);  ///< throws ConfigError
  std::array<double, 5> eval(const std::array<double, kSurrogateAxes>& at) const;
  /// The table read for one pick: eval() at the conditions' depth, clamp start and speed and
  /// the seedling's moisture and root binding, each output clamped to its range (p_lifted,
  /// p_broken, mass lost and root damage to [0, 1], pull-out to >= 0 N).
  std::array<double, 5> read(const plant::PickConditions& c, const plant::Seedling& s) const;
};

class SurrogatePlugModel : public plant::PlugModel {
 public:
  explicit SurrogatePlugModel(SurrogateTable table) : table_(std::move(table)) {}
  /// Load data/surrogate_72.json (or another fit). Throws ConfigError.
  static SurrogatePlugModel load(const std::string& path);
  std::string name() const override { return "surrogate"; }
  /// lifted / broken drawn from the interpolated probabilities with seedling.seed.
  plant::PickOutcome pick(const plant::PickConditions& conditions,
                          const plant::Seedling& seedling) override;
  const SurrogateTable& table() const { return table_; }

 private:
  SurrogateTable table_;
};

/// Registers "dem" (DemPlugModel; the source's params_file is DemParams JSON; packings cached
/// in default_packing_cache_dir()) and "surrogate" (data_dir/surrogate_72.json).
void register_plug_models(plant::PlugModelRegistry& registry);

/// Fit report of fit_surrogate().
struct SurrogateFit {
  SurrogateTable table;
  int dem_runs = 0;
  double rms_mass_lost = 0.0;     ///< at off-grid check points, table vs DEM
  double rms_pull_out_n = 0.0;
  double lifted_agreement = 0.0;  ///< fraction of check points where lifted matches
  int check_points = 0;
  nlohmann::json to_json() const;  ///< the table plus "fit_error" and "dem_runs"
};

/// What a fit runs: the table's axes (depth mm, clamp start mm, insertion speed mm/s,
/// moisture %, root binding) and the pick conditions, needle path included, at a (depth,
/// clamp start, speed) point; called once per distinct point, from the calling thread.
struct SurrogateFitSpec {
  std::array<std::vector<double>, kSurrogateAxes> axes;
  std::function<plant::PickConditions(double depth_mm, double clamp_start_mm, double speed_mm_s)>
      conditions;
  std::string paths;  ///< what the paths are, for the table's file ("HU et al. 2022", "machine …")
};

/// HU et al. 2022's paths (hu2022_conditions) over depth {30, 34, 38} x clamp start {-12, -4, 4}
/// x speed {200, 280} x moisture {30, 45, 60} x root binding {0.5, 1, 1.5}.
SurrogateFitSpec hu2022_fit_spec();

/// Called after each DEM run of a fit with the runs done and the runs in all, one call at a time.
using FitProgress = std::function<void(std::size_t done, std::size_t total)>;

/// Run the DEM at every node of the spec's grid (`variants` packings each) and at `checks`
/// off-grid points; parallel over `threads`, deterministic.
SurrogateFit fit_surrogate(const DemModelOptions& options, int variants = 1, int checks = 12,
                           const SurrogateFitSpec& spec = hu2022_fit_spec(), const FitProgress& progress = {});

}  // namespace rowfeed::plant::dem
