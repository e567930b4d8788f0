#pragma once
/// \file Filling a cell with particles (cached), and one pick: needles follow the path the
/// machine produced, then lift; the outcome is read from the particles.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "plant/dem/params.hpp"
#include "plant/plug_model.hpp"

namespace rowfeed::plant::dem {

/// A settled packing of one cell (mm). Same params, cell and seed -> identical packing.
struct Packing {
  CellGeometry cell{};
  std::uint64_t seed = 0;
  std::vector<double> x_mm, y_mm, z_mm, r_mm;  ///< floor centre at (0, 0, 0), z up
  double top_mm = 0.0;         ///< plug surface height (98th percentile of z + r)
  double solid_fraction = 0.0; ///< particle volume / cell volume below top_mm
  double contacts_per_particle = 0.0;
  double r_min_mm = 0.0, r_max_mm = 0.0;
  std::uint64_t steps = 0;     ///< DEM steps the filling took
  std::size_t size() const { return r_mm.size(); }
};

/// Pour, strike off at the rim, rest. Pure function of (params, cell, seed).
Packing fill_cell(const DemParams& params, const CellGeometry& cell, std::uint64_t seed);

/// Packings per (params, cell, seed), in memory and, when dir is not empty, as files in dir
/// (dem_pack_<hash>.bin). Thread-safe.
class PackingCache {
 public:
  explicit PackingCache(std::string dir = {}) : dir_(std::move(dir)) {}
  std::shared_ptr<const Packing> get(const DemParams& params, const CellGeometry& cell,
                                     std::uint64_t seed);

 private:
  std::string dir_;
  std::mutex mu_;
  std::map<std::string, std::shared_ptr<const Packing>> mem_;
};

/// $TMPDIR/rowfeed-dem-cache, created if missing; empty if it cannot be (memory only then).
std::string default_packing_cache_dir();

/// Text that identifies a packing: everything fill_cell() reads.
std::string packing_key(const DemParams& params, const CellGeometry& cell, std::uint64_t seed);

/// What one pick needs besides the machine's conditions.
struct PlugSetup {
  DemParams params{};
  std::shared_ptr<const Packing> packing;  ///< from fill_cell / PackingCache
  plant::Seedling seedling{};              ///< moisture, root binding, height, seed (bonds)
  std::string vtk_dir;                     ///< non-empty: write ParaView frames there
  double vtk_every_s = 0.01;
};

struct PickResult {
  bool lifted = false;
  bool broken = false;
  double mass_lost_fraction = 0.0;   ///< plug mass not in the lifted main cluster
  double lift_mm = 0.0;              ///< how far the needles rose after the grip (path end)
  double plug_rise_mm = 0.0;         ///< mass-weighted rise of that cluster by then
  double pull_out_force_n = 0.0;     ///< peak upward force of the needles while lifting
  double grip_force_n = 0.0;         ///< mean horizontal squeeze of one finger at grip, N
  int root_bonds_broken = 0;
  int root_bonds_total = 0;
  double force_p10_n = 0.0, force_p90_n = 0.0;          ///< inter-particle normal force at grip
  double overlap_p10_mm = 0.0, overlap_p90_mm = 0.0;    ///< inter-particle overlap at grip
  double contacts_per_particle = 0.0;                   ///< at grip
  int particles = 0;
  std::uint64_t steps = 0;
  std::size_t neighbour_builds = 0;  ///< Verlet list rebuilds during the pick
  /// Fastest particle while the needles enter and close (before the lift), mm/s: what the
  /// entering needles throw (a rebuild is due whenever a particle moves half the skin).
  double entry_max_speed_mm_s = 0.0;
  double entry_max_speed_t_s = 0.0;  ///< when it was reached (path time: < 0 in the approach)
  /// DemParams::approach_clearance_mm: how far above the path's first pose the needles began
  /// (0: no approach), and the approach's length, s.
  double approach_mm = 0.0;
  double approach_s = 0.0;
  /// Smallest gap between a needle's surface and a particle's at the pick's start, mm (< 0:
  /// a needle starts inside a particle).
  double needle_start_gap_mm = 0.0;
  double dt_s = 0.0;
  double rayleigh_time_s = 0.0;      ///< of the smallest particle
  double sim_time_s = 0.0;
  /// Drop phase (DemParams::drop_open_s > 0, lifted and whole plugs only): the needles
  /// open over the cup and the plug leaves them.
  bool drop_simulated = false;
  bool released = false;             ///< no needle touched it for 2 ms within drop_max_s
  double release_delay_s = 0.0;      ///< from the needles starting to open to the last touch
  double release_speed_mm_s = 0.0;   ///< plug's mean downward speed at the last touch
  double wall_s = 0.0;               ///< filled in by tools/ only: the library reads no clock
};

/// The needle path of HU et al. 2022's claw (Table 3 STEP blends): tips enter at speed_mm_s to
/// depth_mm, start closing at clamp_start_mm (< 0: above the plug) from 23.91 to 7.15 mm gap
/// in 0.2 s, hold, lift.
std::vector<plant::NeedleSample> hu2022_path(double depth_mm, double clamp_start_mm,
                                              double speed_mm_s = 280.0,
                                              double needle_angle_deg = 11.0,
                                              double lift_mm = 50.0);

/// Conditions for a pick of tray `cells` along hu2022_path().
plant::PickConditions hu2022_conditions(int cells, double depth_mm, double clamp_start_mm,
                                         double speed_mm_s = 280.0);

/// One pick. Pure function of its arguments (writes VTK frames when asked).
PickResult run_pick(const PlugSetup& setup, const plant::PickConditions& conditions);

/// Virtual compression test: side walls removed, two plates squeeze the settled plug across
/// x at speed_mm_s; returns (deformation mm, force N) pairs every step_mm up to max_mm.
std::vector<std::pair<double, double>> compression_test(const PlugSetup& setup, double max_mm,
                                                        double step_mm = 1.0,
                                                        double speed_mm_s = 50.0);

/// splitmix64: the seeded generator used by filling and bonds.
struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)
};

}  // namespace rowfeed::plant::dem
