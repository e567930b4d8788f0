#pragma once
/// \file Hybrid stepper motor + microstepping driver (2-phase, 50 rotor teeth).
/// The rotor is pulled toward the commanded electrical angle by
/// T = T_pullout(omega) * sin(load angle); the torque is periodic in the load angle with a
/// period of 4 full steps, so a rotor that falls more than 2 full steps behind slips to the
/// next stable point: those are lost steps.
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rowfeed::plant {

struct StepperParams {
  int full_steps_per_rev = 200;            // 1.8 deg hybrid stepper (TIAN et al. 2023 §2.1: stepper drive)
  int microsteps = 8;                      // driver setting (assumption)
  double holding_torque_n_m = 1.2;         // NEMA 23 class motor (assumption, not in the papers)
  double corner_speed_rpm = 600.0;         // torque flat up to here at 48 V, then ~1/omega (assumption)
  double rotor_inertia_kg_m2 = 3.0e-5;     // NEMA 23, 1.2 N m class datasheet order (assumption)
  double electrical_damping_n_m_s = 0.02;  // driver/back-EMF damping of the rotor against the field (assumption)
  double bearing_damping_n_m_s = 1.0e-4;   // viscous loss on absolute speed (assumption)
  double detent_torque_n_m = 0.0;          // unpowered cogging, ~0 for a hybrid motor (brief)
  double command_filter_s = 0.002;         // smoothing of the commanded speed used by the damping

  /// Defaults overridden by the keys present; throws ConfigError naming where.key.
  static StepperParams from_json(const nlohmann::json& j, const std::string& where);
  /// Same, with the keys absent from j taken from base.
  static StepperParams from_json(const nlohmann::json& j, const std::string& where, const StepperParams& base);
  int rotor_teeth() const { return full_steps_per_rev / 4; }
  int microsteps_per_rev() const { return full_steps_per_rev * microsteps; }
};

struct StepperInputs {
  std::int64_t commanded_microsteps = 0;  ///< cumulative, from the pulse train, at the sub-step's end
  /// Mean over the sub-step of the commanded count minus commanded_microsteps, microsteps:
  /// a pulse edge part-way through the sub-step (the count held its old value before it).
  /// 0: the count held commanded_microsteps the whole sub-step.
  double mean_offset_microsteps = 0.0;
  bool enabled = false;                   ///< driver enable (false: no torque)
  double load_torque_n_m = 0.0;           ///< torque the load puts on the shaft, opposing + rotation when > 0
  double load_inertia_kg_m2 = 0.0;        ///< extra inertia rigidly on the shaft (pulley, reflected load)
};

struct StepperState {
  double angle_rad = 0.0;             ///< rotor mechanical angle
  double speed_rad_s = 0.0;
  double commanded_angle_rad = 0.0;   ///< mechanical angle the driver's field points to
  double load_angle_el_rad = 0.0;     ///< commanded - rotor, electrical rad (wrapped to (-pi, pi])
  double motor_torque_n_m = 0.0;
  double pullout_torque_n_m = 0.0;    ///< T_pullout at the present speed
  std::int64_t lost_steps = 0;        ///< commanded - real, full steps (multiples of 4; + = rotor behind)
  bool enabled = false;
};

class Stepper {
 public:
  using Params = StepperParams;
  explicit Stepper(Params p);
  /// Advance dt_s (explicit drift-kick-drift sub-step, dt > 0; stable up to
  /// DriveAxisParams::stable_substep_s() on a belt axis, ~0.5 ms with the shipped machine).
  const StepperState& step(double dt_s, const StepperInputs& in);
  const StepperState& state() const { return state_; }
  const Params& params() const { return p_; }
  /// Pull-out torque at a speed: flat to the corner speed, then falling as 1/omega.
  double pullout_torque_n_m(double speed_rad_s) const;
  /// Mechanical angle of one microstep, rad.
  double microstep_angle_rad() const;
  /// "slow" fault: the driver advances only `fraction` of each new commanded microstep.
  void set_pulse_fraction(double fraction) { pulse_fraction_ = fraction; }
  /// The commanded speed as the damping sees it (filtered), rad/s; it decays to 0 at rest.
  double filtered_command_speed_rad_s() const { return cmd_speed_filt_rad_s_; }
  /// Hold the rotor where it is: speed and filtered command speed to 0 (an axis at rest).
  void settle() {
    state_.speed_rad_s = 0.0;
    cmd_speed_filt_rad_s_ = 0.0;
  }

 private:
  Params p_;
  StepperState state_;
  std::int64_t last_cmd_ = 0;
  double driver_microsteps_ = 0.0;  // what the driver's phase counter says (== command unless slow)
  double pulse_fraction_ = 1.0;
  double cmd_speed_filt_rad_s_ = 0.0;
  double last_cmd_angle_rad_ = 0.0;
  double microstep_rad_;  // 2 pi / microsteps per rev
  double corner_rad_s_;   // corner speed
  double cached_dt_s_ = -1.0, inv_dt_ = 0.0, filter_gain_ = 0.0;          // 1 / dt, the filter's gain at dt
  double cached_load_inertia_kg_m2_ = -1.0, inv_inertia_ = 0.0;           // 1 / (rotor + load inertia)
};

}  // namespace rowfeed::plant
