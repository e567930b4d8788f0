#pragma once
/// \file An analog input in engineering units (scaled by the backend's map).

namespace rowfeed::hal {

class AnalogInput {
 public:
  virtual ~AnalogInput() = default;
  /// Value latched at the backend's last read(), in the unit the symbol table declares.
  virtual double value() const = 0;
};

}  // namespace rowfeed::hal
