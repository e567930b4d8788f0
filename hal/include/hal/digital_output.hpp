#pragma once
/// \file A digital output: a relay, a contactor, a solenoid, a motor enable.

namespace rowfeed::hal {

class DigitalOutput {
 public:
  virtual ~DigitalOutput() = default;
  /// Request the state; it reaches the device at the backend's next write().
  virtual void set(bool on) = 0;
  /// The state last requested.
  virtual bool value() const = 0;
};

}  // namespace rowfeed::hal
