#pragma once
/// \file Electric push rod (DC linear actuator) driving the needles of all claws: 50 mm
/// stroke (TIAN et al. 2023 eq. 14, Y), first-order motor lag, load-dependent slowdown, internal end
/// switches that cut the motor at both ends, position potentiometer.
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "plant/fault.hpp"

namespace rowfeed::plant {

struct PushRodParams {
  double stroke_mm = 50.0;             // TIAN et al. 2023 eq. (14): Y = 50 mm
  double no_load_speed_mm_s = 250.0;   // assumption (no figure in TIAN 2023): a fast actuator so a 24/min cycle fits
  double time_constant_s = 0.02;       // motor + gear spin-up, first order (assumption)
  double brake_time_constant_s = 0.004;  // both inputs on = dynamic brake (assumption)
  double stall_force_n = 500.0;        // speed falls linearly to 0 at this load (assumption)
  double slow_factor = 0.3;            // "slow" fault multiplies the speed
  static PushRodParams from_json(const nlohmann::json& j, const std::string& where);
};

struct PushRodInputs {
  bool extend = false;      ///< motor forward (needles down and closing)
  bool retract = false;     ///< motor reverse; both = brake
  double load_force_n = 0.0;  ///< force opposing the motion (plugs, needle friction), >= 0
};

struct PushRodState {
  double rod_mm = 0.0;       ///< stroke, 0 = retracted
  double speed_mm_s = 0.0;   ///< + = extending
  bool motor_on = false;     ///< powered after the internal end switches
  bool at_retracted_end = false;
  bool at_extended_end = false;
};

class PushRod {
 public:
  using Params = PushRodParams;
  explicit PushRod(Params p, double initial_mm = 0.0);
  const PushRodState& step(double dt_s, const PushRodInputs& in);
  const PushRodState& state() const { return state_; }
  const Params& params() const { return p_; }
  void set_fault(ActiveFault f) { fault_ = f; }
  void set_time(double t_s) { t_s_ = t_s; }
  /// step(dt, in) would change nothing: the rod stands, the inputs leave it unpowered, no fault.
  bool still(const PushRodInputs& in) const {
    const bool ext = in.extend && !in.retract && !state_.at_extended_end;
    const bool ret = in.retract && !in.extend && !state_.at_retracted_end;
    return state_.speed_mm_s == 0.0 && !ext && !ret && !state_.motor_on && fault_.kind == FaultKind::none;
  }

 private:
  Params p_;
  PushRodState state_;
  ActiveFault fault_;
  double t_s_ = 0.0;
};

}  // namespace rowfeed::plant
