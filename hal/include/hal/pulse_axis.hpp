#pragma once
/// \file A pulse-train (PTO) motion axis, as a PLC's motion wizard presents it: the PLC
/// issues step pulses with a trapezoidal profile; it knows only the pulses it issued
/// (the commanded position), never where the carriage really is. Units are mm of travel.

namespace rowfeed::hal {

enum class AxisError {
  none,
  bad_command,      ///< speed or acceleration not positive, or beyond the axis limits
  drive_fault,      ///< the stepper driver reported an alarm
  reference_lost,   ///< home() ran its whole search distance without the reference input
};

struct AxisStatus {
  bool busy = false;   ///< pulses are being issued
  bool done = false;   ///< the last command finished normally (cleared by the next command)
  bool error = false;  ///< the last command was refused or aborted; see `code`
  AxisError code = AxisError::none;
  bool homed = false;  ///< a reference point has been set since power-up
  double commanded_position_mm = 0.0;  ///< pulses issued / pulses per mm, since reference
  double commanded_speed_mm_s = 0.0;   ///< signed pulse rate / pulses per mm
};

/// Commands are latched and take effect at the backend's next write(); status() is the
/// picture from the backend's last read(). A new motion command replaces the one running
/// (blending from the present speed), as S7 motion blocks do.
class PulseAxis {
 public:
  virtual ~PulseAxis() = default;
  /// Move to `target_mm` at up to `speed_mm_s` (> 0), ramping at `accel_mm_s2` (> 0).
  virtual void move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2) = 0;
  /// Move by `distance_mm` (signed) from the present commanded position.
  virtual void move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2) = 0;
  /// Run at `speed_mm_s` (signed: the sign is the direction) until stop(); a jog.
  virtual void move_velocity(double speed_mm_s, double accel_mm_s2) = 0;
  /// Ramp down to standstill at `decel_mm_s2` (> 0).
  virtual void stop(double decel_mm_s2) = 0;
  /// Reference-point seek: run at `speed_mm_s` (signed) until the axis's reference input
  /// switches on, stop there and call that position `home_position_mm`. Gives up with
  /// AxisError::reference_lost after `max_travel_mm` of pulses.
  virtual void home(double speed_mm_s, double accel_mm_s2, double home_position_mm,
                    double max_travel_mm) = 0;
  /// Declare the present commanded position to be `position_mm` (sets `homed`).
  virtual void set_position(double position_mm) = 0;
  /// Clear `error` and `code` (a fault reset).
  virtual void reset_error() = 0;
  virtual AxisStatus status() const = 0;
};

}  // namespace rowfeed::hal
