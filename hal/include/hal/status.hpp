#pragma once
/// \file The one lifecycle and status type every HAL backend shares.
///
/// Lifecycle (as ros2_control's hardware components):
///   unconfigured --init()--> inactive --activate()--> active --deactivate()--> inactive
///   any state --(failure)--> error;  error --deactivate()--> inactive (a fault reset).
///
/// Error policy:
///  - init() fails only on configuration (a missing symbol, an unknown device, a bad map):
///    the run must not start; the message names the file/key.
///  - read()/write() never throw on I/O trouble. A backend that loses its inputs (timeout,
///    dropped link, device fault) moves to `error`, keeps the last values, marks them
///    not fresh, and says why in status().message. The firmware sees that through
///    status() each scan and drives its outputs to their safe state (alarm HAL_FAULT).
///  - A backend leaves `error` only through deactivate() then activate(): the machine stays
///    stopped until an operator's fault reset, even when the link comes back by itself.
///  - deactivate() puts every output the backend drives into its configured safe state.
#include <string>

namespace rowfeed::hal {

enum class State { unconfigured, inactive, active, error };

enum class ErrorKind {
  none,
  config,      ///< configuration refused (init)
  connection,  ///< link lost or refused
  timeout,     ///< inputs older than the watchdog allows
  device,      ///< the device reported a fault (drive alarm, exception response)
};

struct Status {
  State state = State::unconfigured;
  ErrorKind error = ErrorKind::none;
  std::string message;  ///< empty when all is well

  bool ok() const { return state != State::error && error == ErrorKind::none; }
  static Status good(State s) { return Status{s, ErrorKind::none, {}}; }
  static Status bad(ErrorKind e, std::string why) { return Status{State::error, e, std::move(why)}; }
};

const char* to_string(State s);
const char* to_string(ErrorKind e);

}  // namespace rowfeed::hal
