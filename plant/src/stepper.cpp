#include "plant/stepper.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/json_reader.hpp"
#include "plant/sin_cos.hpp"

namespace rowfeed::plant {

StepperParams StepperParams::from_json(const nlohmann::json& j, const std::string& where) {
  return from_json(j, where, StepperParams{});
}

StepperParams StepperParams::from_json(const nlohmann::json& j, const std::string& where, const StepperParams& base) {
  JsonReader r(j, where);
  r.check_keys({"full_steps_per_rev", "microsteps", "holding_torque_n_m", "corner_speed_rpm",
                                "rotor_inertia_kg_m2", "electrical_damping_n_m_s", "bearing_damping_n_m_s",
                                "detent_torque_n_m", "command_filter_s"});
  StepperParams p = base;
  r.read("full_steps_per_rev", p.full_steps_per_rev, 4, 100000);
  if (p.full_steps_per_rev % 4 != 0)
    r.fail("full_steps_per_rev", "expected a multiple of 4 (2-phase motor)");
  r.read("microsteps", p.microsteps, 1, 256);
  r.read("holding_torque_n_m", p.holding_torque_n_m, 1e-6, 1e3);
  r.read("corner_speed_rpm", p.corner_speed_rpm, 1e-3, 1e5);
  r.read("rotor_inertia_kg_m2", p.rotor_inertia_kg_m2, 1e-9, 10.0);
  r.read("electrical_damping_n_m_s", p.electrical_damping_n_m_s, 0.0, 100.0);
  r.read("bearing_damping_n_m_s", p.bearing_damping_n_m_s, 0.0, 100.0);
  r.read("detent_torque_n_m", p.detent_torque_n_m, 0.0, 100.0);
  r.read("command_filter_s", p.command_filter_s, 1e-6, 1.0);
  return p;
}

Stepper::Stepper(Params p)
    : p_(p),
      microstep_rad_(2.0 * std::numbers::pi / p_.microsteps_per_rev()),
      corner_rad_s_(p_.corner_speed_rpm * 2.0 * std::numbers::pi / 60.0) {}

double Stepper::microstep_angle_rad() const { return microstep_rad_; }

double Stepper::pullout_torque_n_m(double speed_rad_s) const {
  const double w = std::abs(speed_rad_s);
  return w <= corner_rad_s_ ? p_.holding_torque_n_m : p_.holding_torque_n_m * corner_rad_s_ / w;
}

const StepperState& Stepper::step(double dt_s, const StepperInputs& in) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  constexpr double per_two_pi = 1.0 / two_pi;
  const std::int64_t delta = in.commanded_microsteps - last_cmd_;
  last_cmd_ = in.commanded_microsteps;
  driver_microsteps_ += static_cast<double>(delta) * pulse_fraction_;
  // The driver's phase counter holds whole microsteps ("slow": it follows a fraction of them;
  // otherwise the count is whole already).
  const double driver_whole = pulse_fraction_ == 1.0 ? driver_microsteps_ : std::round(driver_microsteps_);
  const double cmd_angle = driver_whole * microstep_rad_;
  // The field over the sub-step: the count's mean, each pulse edge at its time (a driver
  // following part of its pulses has its own edges: the end count is used).
  const double field_angle =
      pulse_fraction_ == 1.0 ? (driver_whole + in.mean_offset_microsteps) * microstep_rad_ : cmd_angle;
  if (dt_s != cached_dt_s_) {  // the sub-step is nearly always the same: its divisions once
    cached_dt_s_ = dt_s;
    inv_dt_ = 1.0 / dt_s;
    filter_gain_ = std::min(1.0, dt_s / p_.command_filter_s);
  }
  const double raw_speed = (field_angle - last_cmd_angle_rad_) * inv_dt_;
  last_cmd_angle_rad_ = field_angle;
  cmd_speed_filt_rad_s_ += (raw_speed - cmd_speed_filt_rad_s_) * filter_gain_;

  const double teeth = p_.rotor_teeth();
  const double w = state_.speed_rad_s;
  // Load angle reduced to (-pi, pi] first: cheap and exact trig even for a rotor far behind.
  // Drift-kick-drift: the torques at the half-step angle, the angle moved half a step on each
  // side of the kick (second order in the spring terms, where a plain kick-drift is first).
  const double angle_half = state_.angle_rad + 0.5 * dt_s * w;
  const double raw_el = teeth * (field_angle - angle_half);
  const double load_el = raw_el - two_pi * detail::nearest_whole(raw_el * per_two_pi);
  double torque = 0.0;
  const double tp = pullout_torque_n_m(w);
  if (in.enabled) {
    // Field torque plus the driver's damping of the rotor against the field; the cos factor
    // makes the damping vanish on average while the rotor slips (no net drag from it).
    const detail::SinCos sc = detail::sin_cos(load_el);
    torque = tp * sc.sin + p_.electrical_damping_n_m_s * (cmd_speed_filt_rad_s_ - w) * sc.cos;
  } else if (p_.detent_torque_n_m > 0.0) {
    torque = -p_.detent_torque_n_m * std::sin(4.0 * teeth * angle_half);
  }
  const double net = torque - in.load_torque_n_m - p_.bearing_damping_n_m_s * w;
  if (in.load_inertia_kg_m2 != cached_load_inertia_kg_m2_) {
    cached_load_inertia_kg_m2_ = in.load_inertia_kg_m2;
    inv_inertia_ = 1.0 / (p_.rotor_inertia_kg_m2 + in.load_inertia_kg_m2);
  }
  state_.speed_rad_s = w + net * inv_inertia_ * dt_s;
  state_.angle_rad = angle_half + 0.5 * state_.speed_rad_s * dt_s;

  const double after = teeth * (cmd_angle - state_.angle_rad);
  const double slips = detail::nearest_whole(after * per_two_pi);
  state_.commanded_angle_rad = cmd_angle;
  state_.load_angle_el_rad = after - two_pi * slips;
  state_.motor_torque_n_m = torque;
  state_.pullout_torque_n_m = in.enabled ? tp : 0.0;
  state_.enabled = in.enabled;
  // Full steps the rotor is away from where the PLC's count says: whole slips of the field
  // (4 full steps each) plus any pulses the driver did not follow.
  const double unfollowed = static_cast<double>(in.commanded_microsteps) - driver_whole;
  state_.lost_steps =
      4 * static_cast<std::int64_t>(slips) + (unfollowed == 0.0 ? 0 : std::llround(unfollowed / p_.microsteps));
  return state_;
}

}  // namespace rowfeed::plant
