#include "plant/belt_axis.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

namespace {
constexpr double kG = 9.80665;  // m/s^2
constexpr double kSlowFraction = 0.3;
}  // namespace

BeltAxisParams BeltAxisParams::from_json(const nlohmann::json& j, const std::string& where) {
  return from_json(j, where, BeltAxisParams{});
}

BeltAxisParams BeltAxisParams::from_json(const nlohmann::json& j, const std::string& where,
                                         const BeltAxisParams& base) {
  JsonReader r(j, where);
  r.check_keys({"pulley_diameter_mm", "pulley_inertia_kg_m2", "belt_stiffness_n_per_m",
                                "belt_damping_n_s_per_m", "carriage_mass_kg", "coulomb_friction_n",
                                "viscous_friction_n_s_per_m", "load_force_n", "gravity_fraction", "min_mm",
                                "max_mm", "brake_when_disabled"});
  BeltAxisParams p = base;
  r.read("pulley_diameter_mm", p.pulley_diameter_mm, 1.0, 1000.0);
  r.read("pulley_inertia_kg_m2", p.pulley_inertia_kg_m2, 0.0, 10.0);
  r.read("belt_stiffness_n_per_m", p.belt_stiffness_n_per_m, 1.0, 1e9);
  r.read("belt_damping_n_s_per_m", p.belt_damping_n_s_per_m, 0.0, 1e6);
  r.read("carriage_mass_kg", p.carriage_mass_kg, 1e-3, 1000.0);
  r.read("coulomb_friction_n", p.coulomb_friction_n, 0.0, 1e5);
  r.read("viscous_friction_n_s_per_m", p.viscous_friction_n_s_per_m, 0.0, 1e6);
  r.read("load_force_n", p.load_force_n, 0.0, 1e5);
  r.read("gravity_fraction", p.gravity_fraction, -1.0, 1.0);
  r.read("min_mm", p.min_mm);
  r.read("max_mm", p.max_mm);
  r.read("brake_when_disabled", p.brake_when_disabled);
  if (p.max_mm <= p.min_mm) r.fail("max_mm", "expected > min_mm");
  return p;
}

DriveAxisParams DriveAxisParams::from_json(const nlohmann::json& j, const std::string& where) {
  return from_json(j, where, DriveAxisParams{});
}

DriveAxisParams DriveAxisParams::from_json(const nlohmann::json& j, const std::string& where,
                                           const DriveAxisParams& base) {
  JsonReader r(j, where);
  r.check_keys({"motor", "belt"});
  DriveAxisParams p = base;
  if (auto m = r.sub("motor")) p.motor = StepperParams::from_json(m->json(), m->where(), base.motor);
  if (auto b = r.sub("belt")) p.belt = BeltAxisParams::from_json(b->json(), b->where(), base.belt);
  return p;
}

double DriveAxisParams::steps_per_mm() const {
  return motor.microsteps_per_rev() / (std::numbers::pi * belt.pulley_diameter_mm);
}

namespace {
// Stability limit of drift-kick-drift for x'' + 2 z w x' + w^2 x = 0 with the damping force
// from the velocity at the step's start: the amplification matrix's eigenvalues stay on or
// inside the unit circle while w dt <= 2 (sqrt(1 + z^2) - z).
double dkd_stable_step_s(double stiffness, double damping, double mass) {
  const double w = std::sqrt(stiffness / mass);
  const double z = damping / (2.0 * mass * w);
  return 2.0 / w * (std::sqrt(1.0 + z * z) - z);
}
}  // namespace

double DriveAxisParams::stable_substep_s() const {
  const double r = belt.pulley_radius_m();
  const double belt_k_rot = belt.belt_stiffness_n_per_m * r * r;  // N m/rad at the pulley
  const double field_k_rot = motor.holding_torque_n_m * motor.rotor_teeth();
  const double rotor = dkd_stable_step_s(field_k_rot + belt_k_rot,
                                         motor.electrical_damping_n_m_s + motor.bearing_damping_n_m_s +
                                             belt.belt_damping_n_s_per_m * r * r,
                                         motor.rotor_inertia_kg_m2 + belt.pulley_inertia_kg_m2);
  const double carriage = dkd_stable_step_s(belt.belt_stiffness_n_per_m,
                                            belt.belt_damping_n_s_per_m + belt.viscous_friction_n_s_per_m,
                                            belt.carriage_mass_kg);
  return std::min(rotor, carriage);
}

DriveAxis::DriveAxis(Params p, double initial_mm)
    : p_(p), motor_(p.motor), steps_per_mm_(p.steps_per_mm()), initial_mm_(initial_mm), x_m_(initial_mm * 1e-3) {
  state_.position_mm = initial_mm;
  state_.commanded_mm = initial_mm;
}

void DriveAxis::set_travel(double min_mm, double max_mm) {
  p_.belt.min_mm = min_mm;
  p_.belt.max_mm = std::max(max_mm, min_mm);
  resting_ = false;
}

const DriveAxisState& DriveAxis::step(double dt_s, const DriveAxisInputs& in) {
  if (resting_ && same_inputs(in)) return state_;
  const bool same = same_inputs(in);
  last_in_ = in;
  resting_ = false;
  const BeltAxisParams& b = p_.belt;
  const double r = b.pulley_radius_m();
  const bool faulted = fault_.active(t_s_);
  motor_.set_pulse_fraction(faulted && fault_.kind == FaultKind::slow ? kSlowFraction : 1.0);

  // Belt tension from the pulley's pitch-line travel vs the carriage (unstretched at start),
  // at the half step: rotor and carriage drift half a sub-step, are kicked by the forces
  // there, then drift the other half (as the stepper does).
  const StepperState& m0 = motor_.state();
  const double x_half = x_m_ + 0.5 * dt_s * v_m_s_;
  const double stretch_m = (m0.angle_rad + 0.5 * dt_s * m0.speed_rad_s) * r - (x_half - initial_mm_ * 1e-3);
  const double force_n = b.belt_stiffness_n_per_m * stretch_m + b.belt_damping_n_s_per_m * (m0.speed_rad_s * r - v_m_s_);

  StepperInputs mi;
  mi.commanded_microsteps = in.commanded_microsteps;
  mi.mean_offset_microsteps = in.mean_offset_microsteps;
  mi.enabled = in.enabled;
  mi.load_torque_n_m = force_n * r;
  mi.load_inertia_kg_m2 = b.pulley_inertia_kg_m2;
  const StepperState& m = motor_.step(dt_s, mi);

  const bool held = (faulted && fault_.kind == FaultKind::jammed) || (!in.enabled && b.brake_when_disabled);
  bool stuck = held;
  if (held) {
    v_m_s_ = 0.0;
  } else {
    const double mass = b.carriage_mass_kg;
    const double drive = force_n + in.external_force_n + mass * kG * b.gravity_fraction;
    const double resist = b.coulomb_friction_n + b.load_force_n;
    // Pressed against an end stop by more than friction holds: the step would move it into
    // the stop and put it back (same bits); it is held, and so may come to rest.
    const bool pinned = v_m_s_ == 0.0 && ((x_m_ <= b.min_mm * 1e-3 && drive <= resist) ||
                                          (x_m_ >= b.max_mm * 1e-3 && drive >= -resist));
    if (v_m_s_ == 0.0 && (std::abs(drive) <= resist || pinned)) {
      stuck = true;
    } else {
      const double dir = v_m_s_ != 0.0 ? (v_m_s_ > 0.0 ? 1.0 : -1.0) : (drive > 0.0 ? 1.0 : -1.0);
      const double acc = (drive - dir * resist - b.viscous_friction_n_s_per_m * v_m_s_) / mass;
      const double v_new = v_m_s_ + acc * dt_s;
      // Friction can stop the carriage, never reverse it.
      v_m_s_ = (v_new * dir < 0.0) ? 0.0 : v_new;
    }
  }
  x_m_ = x_half + 0.5 * v_m_s_ * dt_s;

  const double lo = b.min_mm * 1e-3, hi = b.max_mm * 1e-3;
  bool stop = false;
  if (x_m_ <= lo) {
    x_m_ = lo;
    if (v_m_s_ < 0.0) v_m_s_ = 0.0;
    stop = true;
  } else if (x_m_ >= hi) {
    x_m_ = hi;
    if (v_m_s_ > 0.0) v_m_s_ = 0.0;
    stop = true;
  }

  state_.position_mm = x_m_ * 1e3;
  state_.speed_mm_s = v_m_s_ * 1e3;
  state_.commanded_mm = initial_mm_ + static_cast<double>(in.commanded_microsteps) / steps_per_mm_;
  state_.lost_steps = m.lost_steps;
  state_.at_hard_stop = stop;
  state_.belt_force_n = force_n;
  state_.motor = m;
  // At rest the fault's start time is not watched, so an axis with a fault never rests. What
  // the held rotor would still have moved is below 1e-6 mm (tests/plant/test_fast_plant.cpp).
  if (rest_shortcut_ && same && fault_.kind == FaultKind::none && stuck &&
      std::abs(m.speed_rad_s) < kRestSpeed_rad_s &&
      std::abs(motor_.filtered_command_speed_rad_s()) < kRestSpeed_rad_s &&
      std::abs(m.motor_torque_n_m - mi.load_torque_n_m - p_.motor.bearing_damping_n_m_s * m.speed_rad_s) <
          kRestTorque_n_m) {
    motor_.settle();
    state_.motor.speed_rad_s = 0.0;
    resting_ = true;
  }
  return state_;
}

}  // namespace rowfeed::plant
