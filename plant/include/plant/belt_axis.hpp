#pragma once
/// \file Timing-belt linear module driven by a stepper: the belt is a spring-damper between
/// the pulley's pitch circle and the carriage; Coulomb + viscous friction, a resisting load
/// force, gravity for a vertical axis, hard end stops. DriveAxis = Stepper + BeltAxis.
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "plant/fault.hpp"
#include "plant/stepper.hpp"

namespace rowfeed::plant {

struct BeltAxisParams {
  double pulley_diameter_mm = 45.48;        // TIAN et al. 2023 §2.1 (spreading drive pulley)
  double pulley_inertia_kg_m2 = 3.4e-5;     // Al pulley 45.48 mm x 30 mm (assumption)
  double belt_stiffness_n_per_m = 4.0e5;    // 700L100: EA ~ 2e5 N (glass cord, 25.4 mm wide) over ~0.5 m span (assumption)
  double belt_damping_n_s_per_m = 300.0;    // belt + carriage structural damping (assumption)
  double carriage_mass_kg = 3.0;            // carriage + payload (assumption)
  double coulomb_friction_n = 2.0;          // guide rail (assumption)
  double viscous_friction_n_s_per_m = 5.0;  // guide rail (assumption)
  double load_force_n = 20.0;               // resisting belt pull, measured <= 20 N (TIAN et al. 2023 §2.1)
  double gravity_fraction = 0.0;            // 1 = vertical axis, + direction down (payload weight)
  double min_mm = -5.0;                     ///< hard end stop, low side
  double max_mm = 400.0;                    ///< hard end stop, high side
  bool brake_when_disabled = false;         // vertical: holding brake while the driver is off (assumption)

  static BeltAxisParams from_json(const nlohmann::json& j, const std::string& where);
  /// Same, with the keys absent from j taken from base.
  static BeltAxisParams from_json(const nlohmann::json& j, const std::string& where, const BeltAxisParams& base);
  double pulley_radius_m() const { return pulley_diameter_mm * 0.5e-3; }
};

struct DriveAxisParams {
  StepperParams motor;
  BeltAxisParams belt;
  /// {"motor": {...}, "belt": {...}}; throws ConfigError naming where.key.
  static DriveAxisParams from_json(const nlohmann::json& j, const std::string& where);
  /// Same, with the keys absent from j taken from base.
  static DriveAxisParams from_json(const nlohmann::json& j, const std::string& where, const DriveAxisParams& base);
  /// Commanded microsteps per mm of carriage travel: microsteps/rev / (pi * d).
  double steps_per_mm() const;
  /// The longest sub-step, s, at which DriveAxis::step()'s explicit drift-kick-drift is
  /// stable: 2/w (sqrt(1 + z^2) - z) (w, z: natural frequency and damping ratio; the damping
  /// is taken at the step's start) for the rotor's mode (held by the field at holding torque
  /// and by the belt to a still carriage, damped by the driver and the belt) and for the
  /// carriage's (on the belt to a still pulley), whichever is shorter. Within 2 % above the
  /// coupled axis's limit: 0.488 ms against 0.484 ms for the default horizontal axis.
  double stable_substep_s() const;
};

struct DriveAxisInputs {
  std::int64_t commanded_microsteps = 0;  ///< cumulative, from the pulse train, at the sub-step's end
  bool enabled = false;
  double external_force_n = 0.0;          ///< extra force on the carriage, + direction
  double mean_offset_microsteps = 0.0;    ///< StepperInputs::mean_offset_microsteps
};

struct DriveAxisState {
  double position_mm = 0.0;      ///< carriage
  double speed_mm_s = 0.0;
  double commanded_mm = 0.0;     ///< commanded microsteps / steps_per_mm (+ initial position)
  std::int64_t lost_steps = 0;   ///< full steps, commanded - real
  bool at_hard_stop = false;
  double belt_force_n = 0.0;     ///< tension pulling the carriage in +
  StepperState motor;
};

class DriveAxis {
 public:
  using Params = DriveAxisParams;
  /// Carriage and rotor start at rest at initial_mm, commanded count 0 <-> initial_mm.
  DriveAxis(Params p, double initial_mm = 0.0);
  const DriveAxisState& step(double dt_s, const DriveAxisInputs& in);
  const DriveAxisState& state() const { return state_; }
  const Params& params() const { return p_; }
  double steps_per_mm() const { return steps_per_mm_; }
  /// jammed: the carriage is held where it is; slow: the drive follows 30 % of the pulses.
  void set_fault(ActiveFault f) {
    fault_ = f;
    resting_ = false;
  }
  /// Simulated time used to activate the fault (the Machine sets it each sub-step).
  void set_time(double t_s) { t_s_ = t_s; }
  /// Change the hard stops (spread: depends on the tray's claw count).
  void set_travel(double min_mm, double max_mm);
  /// On (the default): once the carriage sticks (or is held) and the rotor's speed, filtered
  /// command speed and net torque are below kRestSpeed_rad_s / kRestTorque_n_m with the same
  /// inputs as the step before, the axis is at rest: step() returns the state unchanged until
  /// an input, the travel or the fault changes. Off: every step integrates (the reference).
  void set_rest_shortcut(bool on) {
    rest_shortcut_ = on;
    resting_ = resting_ && on;
  }
  bool resting() const { return resting_; }
  /// step(dt, in) would return the state unchanged.
  bool resting_for(const DriveAxisInputs& in) const { return resting_ && same_inputs(in); }
  static constexpr double kRestSpeed_rad_s = 1e-4;  ///< rotor and filtered command speed, rad/s
  static constexpr double kRestTorque_n_m = 1e-4;   ///< net torque on the rotor, N m

 private:
  Params p_;
  Stepper motor_;
  DriveAxisState state_;
  double steps_per_mm_;
  double initial_mm_;
  double x_m_ = 0.0, v_m_s_ = 0.0;  // carriage
  bool same_inputs(const DriveAxisInputs& in) const {
    return in.commanded_microsteps == last_in_.commanded_microsteps && in.enabled == last_in_.enabled &&
           in.external_force_n == last_in_.external_force_n &&
           in.mean_offset_microsteps == last_in_.mean_offset_microsteps;
  }
  ActiveFault fault_;
  double t_s_ = 0.0;
  bool rest_shortcut_ = true;
  bool resting_ = false;
  DriveAxisInputs last_in_;
};

}  // namespace rowfeed::plant
