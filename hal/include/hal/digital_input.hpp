#pragma once
/// \file A digital input: a limit switch, a proximity sensor, a push button.

namespace rowfeed::hal {

class DigitalInput {
 public:
  virtual ~DigitalInput() = default;
  /// Signal state latched at the backend's last read(): true = 24 V present.
  virtual bool value() const = 0;
};

}  // namespace rowfeed::hal
