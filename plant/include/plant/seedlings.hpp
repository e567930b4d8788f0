#pragma once
/// \file The seedlings in a tray: which cells hold one and how each plug differs. Drawn from
/// the run's seeded generator, one tray at a time, so a run's trays are reproducible.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/plug_model.hpp"
#include "plant/tray.hpp"

namespace rowfeed::plant {

/// Seedling-to-seedling variation of one batch of trays.
struct SeedlingPopulation {
  double empty_fraction = 0.03;      ///< HU et al. 2022 Table 7: 138-141 of 144 cells held seedlings
  double moisture_mean_pct = 40.0;   ///< TIAN et al. 2023: best at 40 %, good 30-50 %
  double moisture_sd_pct = 3.0;      // assumption: one watering per batch
  double height_mean_mm = 50.0;      ///< TIAN et al. 2023: best at 50 mm, good 40-60 mm
  double height_sd_mm = 5.0;         // assumption
  double root_binding_sd = 0.08;     // assumption; 1 = nominal root mass
  double poor_root_fraction = 0.006; ///< HU et al. 2022: pick failures came from poorly rooted plugs
  double poor_root_min = 0.25, poor_root_max = 0.6;  ///< their binding, uniform (assumption)
  double offset_sd_mm = 1.5;         ///< stem off the cell centre (assumption)

  static SeedlingPopulation from_json(const nlohmann::json& j, const std::string& where);
};

/// One seedling per cell, row-major; `stream` separates trays (use the tray's serial).
std::vector<Seedling> draw_seedlings(const TrayLayout& layout, const SeedlingPopulation& pop,
                                     std::uint64_t run_seed, std::uint64_t stream);

/// Deterministic random numbers from a seed (splitmix64; the transforms are written out so
/// results do not depend on the standard library).
class Random {
 public:
  explicit Random(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next();
  double uniform();            ///< [0, 1)
  double normal();             ///< standard normal, Box-Muller
  /// A stream independent of this one for index i (hash of seed and i).
  static std::uint64_t derive(std::uint64_t seed, std::uint64_t i);

 private:
  std::uint64_t s_;
};

}  // namespace rowfeed::plant
