#pragma once
/// \file One PulseAxis call as data: what a backend queues between the firmware's call and
/// the next write(), what the Modbus command block carries, and what the plant-server
/// replays on the simulated axis. The one place that lists the axis command set.
#include <array>
#include <cstdint>
#include <vector>

#include "hal/pulse_axis.hpp"

namespace rowfeed::hal {

struct AxisCommand {
  /// The PulseAxis call. The values are the Modbus op codes (docs/modbus.md); none is 0, an
  /// empty slot of a command block.
  enum class Op : std::uint16_t {
    none = 0,
    absolute = 1,      ///< move_absolute(target_mm, speed_mm_s, accel_mm_s2)
    relative = 2,      ///< move_relative(distance_mm, speed_mm_s, accel_mm_s2)
    velocity = 3,      ///< move_velocity(speed_mm_s, accel_mm_s2)
    stop = 4,          ///< stop(accel_mm_s2), the deceleration
    home = 5,          ///< home(speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm)
    set_position = 6,  ///< set_position(position_mm)
    reset = 7,         ///< reset_error()
  };
  /// Parameters a command carries on the wire (the longest call, home, has four).
  static constexpr int kParams = 4;

  Op op = Op::none;
  double target_mm = 0.0;         ///< absolute: the target
  double distance_mm = 0.0;       ///< relative: signed distance from the commanded position
  double speed_mm_s = 0.0;        ///< absolute, relative: > 0; velocity, home: signed
  double accel_mm_s2 = 0.0;       ///< absolute, relative, velocity, home; stop: the deceleration
  double home_position_mm = 0.0;  ///< home: the position the reference point is called
  double max_travel_mm = 0.0;     ///< home: the search gives up after this much travel
  double position_mm = 0.0;       ///< set_position: the new commanded position

  static AxisCommand move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2);
  static AxisCommand move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2);
  static AxisCommand move_velocity(double speed_mm_s, double accel_mm_s2);
  static AxisCommand stop(double decel_mm_s2);
  static AxisCommand home(double speed_mm_s, double accel_mm_s2, double home_position_mm, double max_travel_mm);
  static AxisCommand set_position(double position_mm);
  static AxisCommand reset_error();

  /// Whether it makes the axis move (absolute, relative, velocity, home); stop, reset and
  /// set_position are the ones a backend still passes on when it is not active.
  bool is_motion() const;

  /// The call's arguments in call order, unused ones 0: the command block's p1..p4.
  std::array<double, kParams> params() const;
  /// The command from an op code and p1..p4 (a code beyond reset gives Op::none).
  static AxisCommand from_params(std::uint16_t op, const std::array<double, kParams>& p);

  /// Makes the call on `axis` (nothing for Op::none).
  void apply_to(PulseAxis& axis) const;
};

/// The PulseAxis calls turned into AxisCommands, queued in call order for the backend to
/// deliver at its next write(). status() stays the backend's.
class AxisCommandQueue : public PulseAxis {
 public:
  void move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2) override {
    queue.push_back(AxisCommand::move_absolute(target_mm, speed_mm_s, accel_mm_s2));
  }
  void move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2) override {
    queue.push_back(AxisCommand::move_relative(distance_mm, speed_mm_s, accel_mm_s2));
  }
  void move_velocity(double speed_mm_s, double accel_mm_s2) override {
    queue.push_back(AxisCommand::move_velocity(speed_mm_s, accel_mm_s2));
  }
  void stop(double decel_mm_s2) override { queue.push_back(AxisCommand::stop(decel_mm_s2)); }
  void home(double speed_mm_s, double accel_mm_s2, double home_position_mm, double max_travel_mm) override {
    queue.push_back(AxisCommand::home(speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm));
  }
  void set_position(double position_mm) override { queue.push_back(AxisCommand::set_position(position_mm)); }
  void reset_error() override { queue.push_back(AxisCommand::reset_error()); }

  /// The calls not yet delivered, oldest first.
  std::vector<AxisCommand> queue;
};

}  // namespace rowfeed::hal
