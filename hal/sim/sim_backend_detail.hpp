#pragma once
// Private to hal/sim: the device objects behind SimBackend's HAL pointers, shared by
// sim_backend.cpp and backdoor.cpp.
#include <optional>
#include <string>
#include <utility>
#include <vector>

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

struct SimBackend::Axis final : PulseAxis {
  struct Command {
    enum class Op { absolute, relative, velocity, stop, home, set_position, reset } op;
    double a = 0.0, b = 0.0, c = 0.0, d = 0.0;
  };
  std::string name;
  std::string plant_axis;
  std::int64_t plant::MachineCommands::*steps = nullptr;
  PulseGenerator gen;
  bool plant::Sensors::*reference = nullptr;  // nullptr: no RPS wired
  std::vector<const InputPoint*> reference_holds;  // inputs on the same sensor
  std::vector<Command> queue;
  AxisStatus latched;

  Axis(std::string n, AxisLimits lim) : name(std::move(n)), gen(lim) { queue.reserve(8); }

  void push(Command c) { queue.push_back(c); }
  void move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2) override {
    push({Command::Op::absolute, target_mm, speed_mm_s, accel_mm_s2});
  }
  void move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2) override {
    push({Command::Op::relative, distance_mm, speed_mm_s, accel_mm_s2});
  }
  void move_velocity(double speed_mm_s, double accel_mm_s2) override {
    push({Command::Op::velocity, speed_mm_s, accel_mm_s2});
  }
  void stop(double decel_mm_s2) override { push({Command::Op::stop, decel_mm_s2}); }
  void home(double speed_mm_s, double accel_mm_s2, double home_position_mm,
            double max_travel_mm) override {
    push({Command::Op::home, speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm});
  }
  void set_position(double position_mm) override {
    push({Command::Op::set_position, position_mm});
  }
  void reset_error() override { push({Command::Op::reset}); }
  AxisStatus status() const override { return latched; }

  void apply(Duration t) {
    for (const Command& c : queue) {
      switch (c.op) {
        case Command::Op::absolute: gen.move_absolute(t, c.a, c.b, c.c); break;
        case Command::Op::relative: gen.move_relative(t, c.a, c.b, c.c); break;
        case Command::Op::velocity: gen.move_velocity(t, c.a, c.b); break;
        case Command::Op::stop: gen.stop(t, c.a); break;
        case Command::Op::home: gen.home(t, c.a, c.b, c.c, c.d); break;
        case Command::Op::set_position: gen.set_position(t, c.a); break;
        case Command::Op::reset: gen.reset_error(); break;
      }
    }
    queue.clear();
  }
};

}  // namespace rowfeed::hal::sim
