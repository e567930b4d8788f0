#pragma once
/// \file The simulation's back door: what an operator, a test or the terminal does to the
/// simulated machine from outside the PLC (press a button, hold an input, break a sensor)
/// and what it can see (outputs as delivered, the true machine state). Not a hal::
/// interface: the firmware never sees it.
///
/// Holds and panel buttons act at the backend's next read(); faults at their time.
/// Unknown names throw ConfigError naming the nearest symbols.
#include <string>
#include <string_view>

#include "hal/sim/sim_backend.hpp"
#include "plant/fault.hpp"
#include "plant/machine.hpp"

namespace rowfeed::hal::sim {

class SimBackdoor {
 public:
  explicit SimBackdoor(SimBackend& backend) : b_(backend) {}

  /// Press (true) or release a panel button: "start", "stop", "reset", "estop_ok" (the NC
  /// loop: false = E-stop pressed), with or without the "panel." prefix.
  void set_panel(std::string_view button, bool value);
  /// The panel's state: buttons as set, lamps as last written.
  const Panel& panel() const { return b_.panel(); }

  /// Hold a digital input symbol at `value` whatever the plant says (a forced or shorted
  /// input; also seen by an axis whose reference is the same sensor).
  void hold_input(std::string_view symbol, bool value);
  /// Hold an analog input symbol at `value` (its unit).
  void hold_analog(std::string_view symbol, double value);
  /// Release one hold (digital or analog).
  void release(std::string_view symbol);
  void release_all();

  /// A digital input as latched at the last read().
  bool input(std::string_view symbol) const;
  double analog_input(std::string_view symbol) const;
  /// An output as delivered to the plant at the last write() (safe values when not active).
  bool output(std::string_view symbol) const;
  double analog_output(std::string_view symbol) const;

  /// Inject a plant fault ("h_home:stuck_off", "rod:slow@2.5"); throws ConfigError.
  void inject(const plant::FaultSpec& fault);
  void inject(std::string_view spec);
  /// Make the backend report an I/O failure (error state, inputs frozen, outputs safe), as a
  /// real backend does on a lost link: for testing the firmware's HAL_FAULT handling.
  void fail_link(ErrorKind kind, std::string why);

  const plant::MachineState& state() const { return b_.state(); }
  plant::Machine& machine() { return b_.machine(); }
  SimBackend& backend() { return b_; }

 private:
  SimBackend& b_;
};

}  // namespace rowfeed::hal::sim
