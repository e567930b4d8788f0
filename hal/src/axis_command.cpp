#include "hal/axis_command.hpp"

namespace rowfeed::hal {

AxisCommand AxisCommand::move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2) {
  AxisCommand c;
  c.op = Op::absolute;
  c.target_mm = target_mm;
  c.speed_mm_s = speed_mm_s;
  c.accel_mm_s2 = accel_mm_s2;
  return c;
}

AxisCommand AxisCommand::move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2) {
  AxisCommand c;
  c.op = Op::relative;
  c.distance_mm = distance_mm;
  c.speed_mm_s = speed_mm_s;
  c.accel_mm_s2 = accel_mm_s2;
  return c;
}

AxisCommand AxisCommand::move_velocity(double speed_mm_s, double accel_mm_s2) {
  AxisCommand c;
  c.op = Op::velocity;
  c.speed_mm_s = speed_mm_s;
  c.accel_mm_s2 = accel_mm_s2;
  return c;
}

AxisCommand AxisCommand::stop(double decel_mm_s2) {
  AxisCommand c;
  c.op = Op::stop;
  c.accel_mm_s2 = decel_mm_s2;
  return c;
}

AxisCommand AxisCommand::home(double speed_mm_s, double accel_mm_s2, double home_position_mm,
                              double max_travel_mm) {
  AxisCommand c;
  c.op = Op::home;
  c.speed_mm_s = speed_mm_s;
  c.accel_mm_s2 = accel_mm_s2;
  c.home_position_mm = home_position_mm;
  c.max_travel_mm = max_travel_mm;
  return c;
}

AxisCommand AxisCommand::set_position(double position_mm) {
  AxisCommand c;
  c.op = Op::set_position;
  c.position_mm = position_mm;
  return c;
}

AxisCommand AxisCommand::reset_error() {
  AxisCommand c;
  c.op = Op::reset;
  return c;
}

bool AxisCommand::is_motion() const {
  return op == Op::absolute || op == Op::relative || op == Op::velocity || op == Op::home;
}

std::array<double, AxisCommand::kParams> AxisCommand::params() const {
  switch (op) {
    case Op::absolute: return {target_mm, speed_mm_s, accel_mm_s2, 0.0};
    case Op::relative: return {distance_mm, speed_mm_s, accel_mm_s2, 0.0};
    case Op::velocity: return {speed_mm_s, accel_mm_s2, 0.0, 0.0};
    case Op::stop: return {accel_mm_s2, 0.0, 0.0, 0.0};
    case Op::home: return {speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm};
    case Op::set_position: return {position_mm, 0.0, 0.0, 0.0};
    case Op::reset:
    case Op::none: break;
  }
  return {};
}

AxisCommand AxisCommand::from_params(std::uint16_t op, const std::array<double, kParams>& p) {
  switch (static_cast<Op>(op)) {
    case Op::absolute: return move_absolute(p[0], p[1], p[2]);
    case Op::relative: return move_relative(p[0], p[1], p[2]);
    case Op::velocity: return move_velocity(p[0], p[1]);
    case Op::stop: return stop(p[0]);
    case Op::home: return home(p[0], p[1], p[2], p[3]);
    case Op::set_position: return set_position(p[0]);
    case Op::reset: return reset_error();
    case Op::none: break;
  }
  return {};
}

void AxisCommand::apply_to(PulseAxis& axis) const {
  switch (op) {
    case Op::absolute: axis.move_absolute(target_mm, speed_mm_s, accel_mm_s2); break;
    case Op::relative: axis.move_relative(distance_mm, speed_mm_s, accel_mm_s2); break;
    case Op::velocity: axis.move_velocity(speed_mm_s, accel_mm_s2); break;
    case Op::stop: axis.stop(accel_mm_s2); break;
    case Op::home: axis.home(speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm); break;
    case Op::set_position: axis.set_position(position_mm); break;
    case Op::reset: axis.reset_error(); break;
    case Op::none: break;
  }
}

}  // namespace rowfeed::hal
