#pragma once
/// \file Follows every seedling through one machine run and scores it, as HU et al. 2022's trial
/// does: S1 not picked, S2 broken, S3 missed the cup, or success. It watches the machine's
/// geometry only (needle tips against the cells, the arm's motion, the rod), never the
/// firmware: a pick is decided when the needles leave the cells, a drop when they withdraw
/// from the plug over the cups.
///
/// Drop model: a gripped plug hangs on the needles like a pendulum of length swing_length_mm
/// whose grip stiffness sets its natural frequency. The arm's acceleration (horizontal travel
/// and, for each claw, the spreading) drives it; the leaves of neighbouring seedlings, when
/// their spans overlap, couple them like a soft spring that lets go when they are pulled
/// apart. At release the plug falls from where it is with the velocity it has, scattered a
/// little by an uneven release; it misses when it lands farther from the cup's axis than the
/// cup mouth allows.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/machine.hpp"
#include "plant/plug_model.hpp"
#include "plant/seedlings.hpp"

namespace rowfeed::plant {

enum class Fate { empty, pending, not_picked, broken, missed_cup, success };
const char* to_string(Fate f);

struct DropParams {
  double swing_length_mm = 20.0;        ///< grip point to the plug+shoot centre of mass (assumption)
  double grip_frequency_hz = 5.2;       ///< pendulum frequency of a nominal plug on the needles (assumption, calibrated: see README)
  double damping_ratio = 0.12;          ///< soft substrate, low restitution (HU et al. 2022: 0.2-0.6)
  double plug_mass_g = 40.0;            ///< 42 cm^3 cell at 0.794 g/cm^3 plus water and shoot
  double plug_entry_width_mm = 30.0;    ///< the plug's width where it meets the cup mouth
  double foliage_span_per_height = 1.15;///< leaf span / shoot height (HU et al. 2022: 60.6 mm foliage)
  double leaf_stiffness_n_per_mm = 0.004;  ///< interlocked leaves as a spring (assumption)
  double release_fraction = 0.5;        ///< needles let go when the rod is back by this share of its stroke
  /// The two needle pairs never let go at quite the same instant: the plug tips a little as it
  /// leaves them, scattering its landing point by this much (sd) per mm of fall (assumption).
  double release_scatter_per_mm = 0.04;
  static DropParams from_json(const nlohmann::json& j, const std::string& where);
};

/// What happened to one cell.
struct CellRecord {
  int tray = 0, row = 0, column = 0;
  Fate fate = Fate::empty;
  bool decided = false;  ///< its row has been picked (empty cells included)
  PickOutcome pick;
  double insertion_depth_mm = 0.0;    ///< what the machine did at its pick (I_d)
  double clamp_start_mm = 0.0;        ///< tip depth when the needles began to close (C_i)
  double insertion_speed_mm_s = 0.0;  ///< mean tip speed while entering (I_v)
  double landing_error_mm = 0.0;  ///< distance from the cup axis at landing (drops only)
  double swing_deg = 0.0;         ///< plug swing angle at release
};

/// Where the seedlings of the trays worked on are: each is in exactly one of these places.
struct SeedlingPlaces {
  int drawn = 0;       ///< seedlings put into the trays so far (empty cells not counted)
  int in_cells = 0;    ///< still in their cells (not reached yet, or the needles are in them now)
  int on_needles = 0;  ///< lifted and carried, not released yet
  int in_cups = 0;     ///< success
  int failed = 0;      ///< a recorded failure: not picked, broken or missed the cup
};

struct Score {
  int cells = 0, seedlings = 0, not_picked = 0, broken = 0, missed_cup = 0, success = 0;
  /// Success over seedlings present, as the trial reports it (percent).
  double success_pct() const { return seedlings ? 100.0 * success / seedlings : 0.0; }
};

class SeedlingHandling {
 public:
  SeedlingHandling(PlugModel& model, SeedlingPopulation population, std::uint64_t run_seed,
                   DropParams drop = {})
      : model_(model), population_(population), run_seed_(run_seed), drop_(drop) {}
  /// Call after every Machine::step with the same dt. Fills each new tray with seedlings.
  void observe(Machine& machine, double dt_s);
  /// No pick and no carry under way: observe() of an unchanged machine changes nothing but the clock.
  bool idle() const { return phase_ == Phase::idle; }
  /// n observe() calls of dt_s on a machine that has not changed since the last one.
  void idle(double dt_s, int n) {
    for (int i = 0; i < n; ++i) t_s_ += dt_s;
  }
  /// Cells of trays that have been worked on (every cell of a tray once its first row is picked).
  const std::vector<CellRecord>& cells() const { return cells_; }
  /// Totals over the cells of the rows picked so far.
  Score score() const;
  /// Rows decided so far.
  int rows_decided() const { return rows_decided_; }
  SeedlingPlaces places() const;
  /// Empty when every seedling drawn is in exactly one place (SeedlingPlaces); otherwise
  /// what is wrong, naming the cell. Cheap enough to call after every scan.
  std::string conservation_error() const;

 private:
  enum class Phase { idle, in_cells, carrying };
  struct Claw {
    int cell = -1;  // index into cells_ for this pick, -1 when over no seedling cell
    std::vector<NeedleSample> path;
    bool carrying = false;
    double theta_x = 0, omega_x = 0, theta_y = 0, omega_y = 0;  // swing, rad and rad/s
    double omega0 = 0;  // natural frequency, rad/s
    double lateral_prev_mm = 0, lateral_speed_prev_mm_s = 0;
    double half_span_mm = 0;
    bool leaves_linked_right = false;  // interlocked with claw i+1
  };
  void start_pick(const Machine& m);
  void finish_pick(const Machine& m);
  void carry(const Machine& m, double dt_s);
  void release(const Machine& m);
  void ensure_tray(Machine& m);

  PlugModel& model_;
  SeedlingPopulation population_;
  std::uint64_t run_seed_;
  DropParams drop_;
  std::vector<CellRecord> cells_;
  std::vector<Claw> claws_;
  Phase phase_ = Phase::idle;
  int tray_serial_ = -1;
  std::size_t tray_base_ = 0;  // first index of the current tray in cells_
  int pick_row_ = -1;
  double t_s_ = 0.0, pick_t0_s_ = 0.0, max_depth_mm_ = 0.0, grip_rod_mm_ = 0.0;
  double clamp_start_depth_mm_ = 0.0, entry_t_s_ = 0.0;
  bool rod_started_ = false;
  double arm_speed_prev_mm_s_ = 0.0;  // the arm's speed at the last swing step
  double swing_due_s_ = 0.0;          // time since the last swing step
  int rows_decided_ = 0;
  int drawn_ = 0;  // seedlings present in the trays when they were filled
  int sample_skip_ = 0;
  std::vector<double> leaf_force_n_;  // carry()'s per-claw leaf forces, kept to spare an allocation a sub-step
  std::vector<double> swing_y_sin_, swing_y_cos_;  // carry()'s sin and cos of theta_y per claw
};

}  // namespace rowfeed::plant
