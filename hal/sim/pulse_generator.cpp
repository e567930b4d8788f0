#include "hal/sim/pulse_generator.hpp"

#include <algorithm>
#include <cmath>

#include "common/rounding.hpp"

namespace rowfeed::hal::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Commands at exactly the limit must pass although mm -> pulses conversions round.
constexpr double kLimitSlack = 1.0 + 1e-9;

double sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }
}  // namespace

PulseGenerator::PulseGenerator(AxisLimits limits) : limits_(limits) {}

bool PulseGenerator::valid_speed(double speed_mm_s) const {
  const double s = std::fabs(speed_mm_s);
  return std::isfinite(s) && s > 0.0 && s <= limits_.max_speed_mm_s * kLimitSlack;
}

bool PulseGenerator::valid_accel(double accel_mm_s2) const {
  return std::isfinite(accel_mm_s2) && accel_mm_s2 > 0.0 &&
         accel_mm_s2 <= limits_.max_accel_mm_s2 * kLimitSlack;
}

void PulseGenerator::evaluate(Duration t) {
  t = std::max(t, t_);
  t_ = t;
  if (phase_ == Phase::idle) {
    v_ = 0.0;
    return;
  }
  const double tau = to_seconds(t - start_);
  if (tau >= end_s_) {
    x_ = end_x_;
    v_ = 0.0;
    count_ = round_half_away(x_);
    finish();
    return;
  }
  int i = nseg_ - 1;
  while (i > 0 && seg_[i].t0_s > tau) --i;
  const Segment& s = seg_[i];
  const double dt = tau - s.t0_s;
  x_ = s.x0 + s.v0 * dt + 0.5 * s.a * dt * dt;
  v_ = s.v0 + s.a * dt;
  count_ = round_half_away(x_);
}

void PulseGenerator::finish() {
  switch (phase_) {
    case Phase::move:
      done_ = true;
      break;
    case Phase::stopping:
      done_ = !error_;
      break;
    case Phase::home_return:
      done_ = true;
      homed_ = true;
      break;
    case Phase::idle:
    case Phase::jog:
    case Phase::seek:
      break;
  }
  phase_ = Phase::idle;
  nseg_ = 0;
}

void PulseGenerator::begin_profile(Duration t) {
  start_ = t;
  nseg_ = 0;
  build_t_ = 0.0;
  build_x_ = x_;
  build_v_ = v_;
}

void PulseGenerator::push_segment(double duration_s, double a, double v_end) {
  if (!(duration_s > 0.0)) return;
  seg_[static_cast<std::size_t>(nseg_++)] = Segment{build_t_, build_x_, build_v_, a};
  build_x_ += build_v_ * duration_s + 0.5 * a * duration_s * duration_s;
  build_v_ = v_end;
  build_t_ += duration_s;
}

// Trapezoid (or triangle) from the present position and speed to standstill on `target`:
// first brake to zero if moving away or too fast to stop in time, then ramp to the peak
// speed (up, or down when above vmax), cruise, ramp down.
void PulseGenerator::plan_move(double target, double vmax, double a) {
  for (int guard = 0; guard < 2; ++guard) {
    const double d = target - build_x_;
    const double v = build_v_;
    const bool away = v != 0.0 && sign(v) != sign(d);
    const bool overshoot = std::fabs(v) * std::fabs(v) / (2.0 * a) > std::fabs(d);
    if (!away && !overshoot) break;
    push_segment(std::fabs(v) / a, -sign(v) * a, 0.0);
  }
  const double d = target - build_x_;
  const double s = sign(d);
  const double dist = std::fabs(d);
  if (dist > 0.0) {
    const double u = std::fabs(build_v_);
    const double vp = u > vmax ? vmax : std::min(vmax, std::sqrt(a * dist + 0.5 * u * u));
    const double d1 = std::fabs(vp * vp - u * u) / (2.0 * a);
    const double d3 = vp * vp / (2.0 * a);
    const double cruise = std::max(0.0, dist - d1 - d3) / vp;
    push_segment(std::fabs(vp - u) / a, s * sign(vp - u) * a, s * vp);
    push_segment(cruise, 0.0, s * vp);
    push_segment(vp / a, -s * a, 0.0);
  }
  end_s_ = build_t_;
  end_x_ = target;
}

void PulseGenerator::plan_velocity(double v_target, double a, bool hold) {
  push_segment(std::fabs(v_target - build_v_) / a, sign(v_target - build_v_) * a, v_target);
  if (hold) {
    seg_[static_cast<std::size_t>(nseg_++)] = Segment{build_t_, build_x_, v_target, 0.0};
    end_s_ = kInf;
    end_x_ = build_x_;
  } else {
    end_s_ = build_t_;
    end_x_ = static_cast<double>(std::llround(build_x_));
  }
}

void PulseGenerator::refuse(Duration t, hal::AxisError code) {
  error_ = true;
  code_ = code;
  done_ = false;
  if (phase_ == Phase::idle) return;
  begin_profile(t);
  plan_velocity(0.0, limits_.max_accel_mm_s2 * limits_.pulses_per_mm, false);
  phase_ = Phase::stopping;
}

void PulseGenerator::move_absolute(Duration t, double target_mm, double speed_mm_s,
                                   double accel_mm_s2) {
  evaluate(t);
  if (!valid_speed(speed_mm_s) || speed_mm_s < 0.0 || !valid_accel(accel_mm_s2) ||
      !std::isfinite(target_mm)) {
    refuse(t_, hal::AxisError::bad_command);
    return;
  }
  const double target =
      static_cast<double>(origin_ + std::llround(target_mm * limits_.pulses_per_mm));
  begin_profile(t_);
  plan_move(target, speed_mm_s * limits_.pulses_per_mm, accel_mm_s2 * limits_.pulses_per_mm);
  phase_ = Phase::move;
  done_ = error_ = false;
  code_ = hal::AxisError::none;
}

void PulseGenerator::move_relative(Duration t, double distance_mm, double speed_mm_s,
                                   double accel_mm_s2) {
  evaluate(t);
  if (!std::isfinite(distance_mm)) {
    refuse(t_, hal::AxisError::bad_command);
    return;
  }
  const double here_mm = static_cast<double>(count_ - origin_) / limits_.pulses_per_mm;
  // Rounded in pulses, so that n relative moves of d add up to exactly n * round(d * ppm).
  const double target_mm =
      here_mm + static_cast<double>(std::llround(distance_mm * limits_.pulses_per_mm)) /
                    limits_.pulses_per_mm;
  move_absolute(t_, target_mm, speed_mm_s, accel_mm_s2);
}

void PulseGenerator::move_velocity(Duration t, double speed_mm_s, double accel_mm_s2) {
  evaluate(t);
  if (!valid_speed(speed_mm_s) || !valid_accel(accel_mm_s2)) {
    refuse(t_, hal::AxisError::bad_command);
    return;
  }
  begin_profile(t_);
  plan_velocity(speed_mm_s * limits_.pulses_per_mm, accel_mm_s2 * limits_.pulses_per_mm, true);
  phase_ = Phase::jog;
  done_ = error_ = false;
  code_ = hal::AxisError::none;
}

void PulseGenerator::stop(Duration t, double decel_mm_s2) {
  evaluate(t);
  if (!valid_accel(decel_mm_s2)) decel_mm_s2 = limits_.max_accel_mm_s2;
  if (phase_ == Phase::idle) {
    done_ = !error_;
    return;
  }
  begin_profile(t_);
  plan_velocity(0.0, decel_mm_s2 * limits_.pulses_per_mm, false);
  phase_ = Phase::stopping;
  done_ = false;
}

void PulseGenerator::home(Duration t, double speed_mm_s, double accel_mm_s2,
                          double home_position_mm, double max_travel_mm) {
  evaluate(t);
  if (!valid_speed(speed_mm_s) || !valid_accel(accel_mm_s2) || !std::isfinite(home_position_mm) ||
      !std::isfinite(max_travel_mm) || !(max_travel_mm > 0.0)) {
    refuse(t_, hal::AxisError::bad_command);
    return;
  }
  seek_speed_ = speed_mm_s * limits_.pulses_per_mm;
  seek_accel_ = accel_mm_s2 * limits_.pulses_per_mm;
  seek_start_x_ = x_;
  seek_max_pulses_ = max_travel_mm * limits_.pulses_per_mm;
  home_position_mm_ = home_position_mm;
  begin_profile(t_);
  plan_velocity(seek_speed_, seek_accel_, true);
  phase_ = Phase::seek;
  done_ = error_ = false;
  code_ = hal::AxisError::none;
}

void PulseGenerator::set_position(Duration t, double position_mm) {
  evaluate(t);
  if (phase_ != Phase::idle || !std::isfinite(position_mm)) {
    refuse(t_, hal::AxisError::bad_command);
    return;
  }
  origin_ = count_ - std::llround(position_mm * limits_.pulses_per_mm);
  homed_ = true;
}

void PulseGenerator::reset_error() {
  error_ = false;
  code_ = hal::AxisError::none;
}

std::int64_t PulseGenerator::advance_to(Duration t) {
  evaluate(t);
  if (phase_ == Phase::seek && std::fabs(x_ - seek_start_x_) >= seek_max_pulses_) {
    error_ = true;
    code_ = hal::AxisError::reference_lost;
    begin_profile(t_);
    plan_velocity(0.0, seek_accel_, false);
    phase_ = Phase::stopping;
  }
  return count_;
}

void PulseGenerator::reference(Duration t, bool on) {
  if (phase_ != Phase::seek || !on) return;
  evaluate(t);
  if (phase_ != Phase::seek) return;
  const std::int64_t latch = count_;
  origin_ = latch - std::llround(home_position_mm_ * limits_.pulses_per_mm);
  begin_profile(t_);
  plan_move(static_cast<double>(latch), std::fabs(seek_speed_), seek_accel_);
  phase_ = Phase::home_return;
}

hal::AxisStatus PulseGenerator::status() const {
  hal::AxisStatus s;
  s.busy = phase_ != Phase::idle;
  s.done = done_;
  s.error = error_;
  s.code = code_;
  s.homed = homed_;
  s.commanded_position_mm = static_cast<double>(count_ - origin_) / limits_.pulses_per_mm;
  s.commanded_speed_mm_s = v_ / limits_.pulses_per_mm;
  return s;
}

Duration PulseGenerator::motion_end() const {
  if (phase_ == Phase::idle) return t_;
  if (!std::isfinite(end_s_)) return Duration::max();
  return start_ + Duration{static_cast<std::int64_t>(std::ceil(end_s_ * 1e9))};
}

}  // namespace rowfeed::hal::sim
