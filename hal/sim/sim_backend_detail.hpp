#pragma once
// Private to hal/sim: the device objects behind SimBackend's HAL pointers, shared by
// sim_backend.cpp and backdoor.cpp.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hal/axis_command.hpp"
#include "hal/sim/sim_backend.hpp"

namespace rowfeed::hal::sim {

struct SimBackend::Source {
  enum class Kind { sensor, panel, constant } kind = Kind::constant;
  bool plant::Sensors::*sensor = nullptr;
  bool Panel::*panel = nullptr;
  bool constant = false;
  std::string name;
};

struct SimBackend::Sink {
  enum class Kind { command, panel, none } kind = Kind::none;
  bool plant::MachineCommands::*command = nullptr;
  bool Panel::*panel = nullptr;
  std::string name;
};

struct SimBackend::InputPoint final : DigitalInput {
  std::string symbol;
  Source source;
  bool latched = false;
  std::optional<bool> hold;  // backdoor override
  bool value() const override { return latched; }
};

struct SimBackend::AnalogInputPoint final : AnalogInput {
  std::string symbol;
  std::string signal;
  double plant::Sensors::*field = nullptr;
  double latched = 0.0;
  std::optional<double> hold;
  double value() const override { return latched; }
};

struct SimBackend::OutputPoint final : DigitalOutput {
  std::string symbol;
  Sink sink;
  bool safe = false;
  bool requested = false;
  bool delivered = false;
  void set(bool on) override { requested = on; }
  bool value() const override { return requested; }
};

struct SimBackend::AnalogOutputPoint final : AnalogOutput {
  std::string symbol;
  double safe = 0.0;
  double requested = 0.0;
  double delivered = 0.0;
  void set(double v) override { requested = v; }
  double value() const override { return requested; }
};

// The firmware's calls are queued (AxisCommandQueue) and reach the pulse generator at the
// next write(), stamped with the plant's time.
struct SimBackend::Axis final : AxisCommandQueue {
  std::string name;
  std::string plant_axis;
  std::int64_t plant::MachineCommands::*steps = nullptr;
  double plant::MachineCommands::*offset = nullptr;
  PulseGenerator gen;
  bool plant::Sensors::*reference = nullptr;  // nullptr: no RPS wired
  std::vector<const InputPoint*> reference_holds;  // inputs on the same sensor
  AxisStatus latched;

  Axis(std::string n, AxisLimits lim) : name(std::move(n)), gen(lim) { queue.reserve(8); }

  AxisStatus status() const override { return latched; }

  /// The pulse train over the sub-step ending at t into the plant's commands: the count at t
  /// and the pulse edges' timing within the sub-step (plant::mean_count_offset).
  void advance(Duration t, plant::MachineCommands& cmd) {
    if (gen.idle()) {  // nothing issued: the count holds
      cmd.*steps = gen.hold(t);
      cmd.*offset = 0.0;
      return;
    }
    const double x0 = gen.exact_pulses();
    const std::int64_t c0 = gen.pulses();
    cmd.*steps = gen.advance_to(t);
    // No edge in the sub-step (a slow train's usual case): nothing to place.
    cmd.*offset = cmd.*steps == c0 ? 0.0 : plant::mean_count_offset(x0, gen.exact_pulses());
  }

  void apply(Duration t) {
    using Op = AxisCommand::Op;
    for (const AxisCommand& c : queue) {
      switch (c.op) {
        case Op::absolute: gen.move_absolute(t, c.target_mm, c.speed_mm_s, c.accel_mm_s2); break;
        case Op::relative: gen.move_relative(t, c.distance_mm, c.speed_mm_s, c.accel_mm_s2); break;
        case Op::velocity: gen.move_velocity(t, c.speed_mm_s, c.accel_mm_s2); break;
        case Op::stop: gen.stop(t, c.accel_mm_s2); break;
        case Op::home: gen.home(t, c.speed_mm_s, c.accel_mm_s2, c.home_position_mm, c.max_travel_mm); break;
        case Op::set_position: gen.set_position(t, c.position_mm); break;
        case Op::reset: gen.reset_error(); break;
        case Op::none: break;
      }
    }
    queue.clear();
  }
};

}  // namespace rowfeed::hal::sim
