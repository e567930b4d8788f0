#pragma once
/// \file An analog output in engineering units (scaled by the backend's map).

namespace rowfeed::hal {

class AnalogOutput {
 public:
  virtual ~AnalogOutput() = default;
  /// Request a value in the symbol's unit; it reaches the device at the next write().
  virtual void set(double value) = 0;
  virtual double value() const = 0;
};

}  // namespace rowfeed::hal
