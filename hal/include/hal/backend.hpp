#pragma once
/// \file A HAL backend: the whole machine's I/O as the firmware sees it. The composition
/// root (tools/rowfeed main) builds one from configuration (sim, modbus, replay) and hands
/// the firmware a reference; nothing else chooses or knows the backend.
///
/// Each scan: read(now, period) -> program -> write(now, period). A simulation backend
/// advances its plant by `period` at the end of write(); a real one exchanges I/O.
#include <string_view>

#include "hal/analog_input.hpp"
#include "hal/analog_output.hpp"
#include "hal/clock.hpp"
#include "hal/digital_input.hpp"
#include "hal/digital_output.hpp"
#include "hal/pulse_axis.hpp"
#include "hal/status.hpp"

namespace rowfeed::hal {

class Backend {
 public:
  virtual ~Backend() = default;

  // Lifecycle, see status.hpp for the states and the error policy.
  virtual Status init() = 0;
  virtual Status activate() = 0;
  virtual Status deactivate() = 0;
  virtual Status status() const = 0;

  /// Refresh every input and every axis status; called once at the top of each scan.
  virtual void read(Duration now, Duration period) = 0;
  /// Send outputs and axis commands (simulation: then advance the plant by `period`).
  virtual void write(Duration now, Duration period) = 0;

  /// Devices by symbol name (axes by axis name); nullptr when the backend has none.
  virtual DigitalInput* digital_input(std::string_view symbol) = 0;
  virtual DigitalOutput* digital_output(std::string_view symbol) = 0;
  virtual AnalogInput* analog_input(std::string_view symbol) = 0;
  virtual AnalogOutput* analog_output(std::string_view symbol) = 0;
  virtual PulseAxis* pulse_axis(std::string_view axis) = 0;
};

}  // namespace rowfeed::hal
