#pragma once
/// \file The PLC's pulse-train output (PTO) for one motion axis, as the S7-200 SMART motion
/// axis produces it: trapezoidal profiles, jog, stop, reference-point seek.
///
/// Time is explicit: a command takes effect at the time it is given, and advance_to(t) returns
/// the cumulative pulse count issued up to t. The count is the profile's position evaluated in
/// closed form (x0 + v0 t + a t^2 / 2 per segment, from the start of the profile) and rounded
/// once, so it never drifts however long the run; a positioning move ends on its exact
/// integer target.
#include <array>
#include <cstdint>
#include <limits>

#include "hal/clock.hpp"
#include "hal/pulse_axis.hpp"

namespace rowfeed::hal::sim {

/// Per-axis limits, as entered in the motion wizard.
struct AxisLimits {
  double pulses_per_mm = 1.0;        ///< pulses (microsteps) per mm of travel, > 0
  double max_speed_mm_s = 1000.0;    ///< highest speed a command may ask for, mm/s
  double max_accel_mm_s2 = 5000.0;   ///< highest acceleration a command may ask for, mm/s^2
};

class PulseGenerator {
 public:
  explicit PulseGenerator(AxisLimits limits);

  // Commands, effective at time `t` (>= the last time evaluated). An accepted motion command
  // clears done and error (they describe the last command); a refused one
  // (AxisError::bad_command) ramps a moving axis down at the maximum acceleration.
  /// Move to `target_mm` (commanded coordinates) at up to `speed_mm_s`, ramps `accel_mm_s2`.
  void move_absolute(Duration t, double target_mm, double speed_mm_s, double accel_mm_s2);
  /// Move by `distance_mm` (signed) from the pulses issued so far.
  void move_relative(Duration t, double distance_mm, double speed_mm_s, double accel_mm_s2);
  /// Ramp to `speed_mm_s` (signed) and hold it until the next command.
  void move_velocity(Duration t, double speed_mm_s, double accel_mm_s2);
  /// Ramp to standstill at `decel_mm_s2` (not positive or above the limit: the limit is used;
  /// a stop is never refused).
  void stop(Duration t, double decel_mm_s2);
  /// Seek the reference input at `speed_mm_s` (signed); on it, latch that pulse as
  /// `home_position_mm`, ramp down and return to the latched pulse. reference_lost after
  /// `max_travel_mm` of pulses without the input.
  void home(Duration t, double speed_mm_s, double accel_mm_s2, double home_position_mm,
            double max_travel_mm);
  /// Declare the present commanded position `position_mm` (refused while busy).
  void set_position(Duration t, double position_mm);
  void reset_error();

  /// Evaluate the profile at `t` (>= the last time evaluated); returns the cumulative pulse
  /// count issued since power-up (signed, + = positive direction).
  std::int64_t advance_to(Duration t);
  /// The reference (RPS) input as sampled at `t`, after advance_to(t). Only a seek uses it.
  void reference(Duration t, bool on);

  hal::AxisStatus status() const;
  std::int64_t pulses() const { return count_; }
  /// Profile position at the last evaluation, in pulses, unrounded.
  double exact_pulses() const { return x_; }
  /// Pulse rate at the last evaluation, pulses/s, signed.
  double pulse_rate() const { return v_; }
  bool seeking() const { return phase_ == Phase::seek; }
  /// No profile running: the count stays where it is until the next command.
  bool idle() const { return phase_ == Phase::idle; }
  /// advance_to(t) of an idle generator, inline (the count holds; only the time moves).
  std::int64_t hold(Duration t) {
    if (t > t_) t_ = t;
    return count_;
  }
  /// When the present profile reaches standstill (Duration::max() for a jog; the last
  /// evaluated time when idle).
  Duration motion_end() const;
  const AxisLimits& limits() const { return limits_; }

 private:
  enum class Phase { idle, move, jog, stopping, seek, home_return };
  struct Segment {
    double t0_s = 0.0;  // from the profile's start
    double x0 = 0.0;    // pulses
    double v0 = 0.0;    // pulses/s
    double a = 0.0;     // pulses/s^2
  };

  void evaluate(Duration t);
  void begin_profile(Duration t);
  void push_segment(double duration_s, double a, double v_end);
  void plan_move(double target_pulses, double vmax, double a);
  void plan_velocity(double v_target, double a, bool hold);
  void refuse(Duration t, hal::AxisError code);
  void finish();
  bool valid_speed(double speed_mm_s) const;
  bool valid_accel(double accel_mm_s2) const;

  AxisLimits limits_;
  Duration t_{0};           // last evaluated time
  double x_ = 0.0;          // pulses at t_
  double v_ = 0.0;          // pulses/s at t_
  std::int64_t count_ = 0;  // llround(x_)
  std::int64_t origin_ = 0; // pulse count that is commanded position 0

  Phase phase_ = Phase::idle;
  Duration start_{0};
  std::array<Segment, 6> seg_{};
  int nseg_ = 0;
  double end_s_ = 0.0;     // profile end (from start_), infinity for a held speed
  double end_x_ = 0.0;     // position at the end (exact integer for moves)
  // Cursor state while building a profile.
  double build_t_ = 0.0, build_x_ = 0.0, build_v_ = 0.0;

  // Reference-point seek.
  double seek_start_x_ = 0.0;
  double seek_max_pulses_ = 0.0;
  double home_position_mm_ = 0.0;
  double seek_speed_ = 0.0, seek_accel_ = 0.0;  // pulses/s, pulses/s^2

  bool done_ = false;
  bool error_ = false;
  hal::AxisError code_ = hal::AxisError::none;
  bool homed_ = false;
};

}  // namespace rowfeed::hal::sim
