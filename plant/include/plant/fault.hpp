#pragma once
/// \file Fault injection: which part misbehaves, how, and from which simulated time.
#include <string>
#include <string_view>

namespace rowfeed::plant {

enum class FaultKind {
  none,
  stuck_on,     ///< sensor: the PLC input reads true whatever the geometry
  stuck_off,    ///< sensor: the PLC input reads false whatever the geometry
  broken_wire,  ///< sensor: the wire reads 0 V (false for NO and NC alike; analog reads 0)
  jammed,       ///< actuator: stops moving where it is (a stepper then stalls and loses steps)
  slow,         ///< actuator: speed x0.3 (stepper axes: the drive follows 30 % of the pulses)
};

/// "stuck_on", "stuck_off", "broken_wire", "jammed", "slow".
std::string_view to_string(FaultKind kind);
/// Inverse of to_string; throws ConfigError naming `where` and the accepted names.
FaultKind fault_kind_from_string(std::string_view name, const std::string& where);

/// One injected fault, active from simulated time at_s (>= 0).
struct FaultSpec {
  std::string target;  ///< a name from Machine::list_faults(), e.g. "h_home", "rod"
  FaultKind kind = FaultKind::none;
  double at_s = 0.0;   ///< simulated time the fault appears, s
  /// Parse "NAME:KIND[@T]" ("h_home:stuck_off", "rod:slow@2.5"); throws ConfigError.
  /// Checks the syntax and the kind name only; Machine::inject checks the target.
  static FaultSpec parse(std::string_view text);
};

/// A fault as it sits in a model: kind and start time; active(t) once t >= at_s.
struct ActiveFault {
  FaultKind kind = FaultKind::none;
  double at_s = 0.0;
  bool active(double t_s) const { return kind != FaultKind::none && t_s >= at_s; }
};

}  // namespace rowfeed::plant
