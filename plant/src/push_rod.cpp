#include "plant/push_rod.hpp"

#include <algorithm>
#include <cmath>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

PushRodParams PushRodParams::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"stroke_mm", "no_load_speed_mm_s", "time_constant_s", "brake_time_constant_s",
                                "stall_force_n", "slow_factor"});
  PushRodParams p;
  r.read("stroke_mm", p.stroke_mm, 1.0, 1000.0);
  r.read("no_load_speed_mm_s", p.no_load_speed_mm_s, 1e-3, 1e4);
  r.read("time_constant_s", p.time_constant_s, 1e-5, 10.0);
  r.read("brake_time_constant_s", p.brake_time_constant_s, 1e-5, 10.0);
  r.read("stall_force_n", p.stall_force_n, 1e-3, 1e6);
  r.read("slow_factor", p.slow_factor, 0.0, 1.0);
  return p;
}

PushRod::PushRod(Params p, double initial_mm) : p_(p) {
  state_.rod_mm = std::clamp(initial_mm, 0.0, p_.stroke_mm);
  state_.at_retracted_end = state_.rod_mm <= 0.0;
  state_.at_extended_end = state_.rod_mm >= p_.stroke_mm;
}

const PushRodState& PushRod::step(double dt_s, const PushRodInputs& in) {
  const bool faulted = fault_.active(t_s_);
  if (faulted && fault_.kind == FaultKind::jammed) {
    state_.speed_mm_s = 0.0;
    state_.motor_on = in.extend != in.retract;  // powered, stalled
    return state_;
  }
  // The internal end switches open the motor circuit in the direction of travel only.
  const bool ext = in.extend && !in.retract && !state_.at_extended_end;
  const bool ret = in.retract && !in.extend && !state_.at_retracted_end;
  state_.motor_on = ext || ret;
  double target = 0.0, tau = p_.time_constant_s;
  if (state_.motor_on) {
    const double load = std::clamp(in.load_force_n / p_.stall_force_n, 0.0, 1.0);
    target = (ext ? 1.0 : -1.0) * p_.no_load_speed_mm_s * (1.0 - load);
    if (faulted && fault_.kind == FaultKind::slow) target *= p_.slow_factor;
  } else if (in.extend && in.retract) {
    tau = p_.brake_time_constant_s;
  }
  // The speed's first-order lag solved exactly over the sub-step (any dt): the speed relaxes
  // by exp(-dt / tau) and the rod travels that curve's integral.
  const double decay = std::exp(-dt_s / tau);
  const double gap = state_.speed_mm_s - target;
  state_.rod_mm += target * dt_s + gap * tau * (1.0 - decay);
  state_.speed_mm_s = target + gap * decay;
  if (state_.rod_mm <= 0.0) {
    state_.rod_mm = 0.0;
    state_.speed_mm_s = std::max(state_.speed_mm_s, 0.0);
  } else if (state_.rod_mm >= p_.stroke_mm) {
    state_.rod_mm = p_.stroke_mm;
    state_.speed_mm_s = std::min(state_.speed_mm_s, 0.0);
  }
  state_.at_retracted_end = state_.rod_mm <= 0.0;
  state_.at_extended_end = state_.rod_mm >= p_.stroke_mm;
  return state_;
}

}  // namespace rowfeed::plant
