#pragma once
/// \file The process image <-> HAL backend exchange, once per scan, and the safe state.
///
/// Binding (at construction): every BOOL symbol of the I area is looked up as
/// backend.digital_input(name), every AIW symbol as analog_input, every BOOL Q symbol as
/// digital_output, every AQW symbol as analog_output. Byte/word symbols in I/Q are views of
/// the bound bits and are not bound themselves.
///
/// Input filter: each digital input passes a delay filter before it reaches the I area, as
/// the input filters of an S7-200 SMART (Symbol::input_filter, per symbol). A new state is
/// taken once every read for at least the filter time has returned it; a shorter pulse (a
/// contact bouncing) never reaches the program. The first read takes the input as it is.
///
/// Safe state (latched until leave_safe_state()): every output gets its Symbol::safe_value at
/// each write, whatever the program or a force says; each axis gets stop(decel) once on
/// entry, and motion commands (move_*, home) through axis() are dropped while safe.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "firmware/process_image.hpp"
#include "hal/backend.hpp"

namespace rowfeed::firmware {

class GuardedAxis;

class IoBinding {
 public:
  /// Throws ConfigError naming every symbol and axis the backend lacks.
  IoBinding(hal::Backend& backend, ProcessImage& image, std::vector<std::string> axes);
  ~IoBinding();
  IoBinding(const IoBinding&) = delete;
  IoBinding& operator=(const IoBinding&) = delete;

  /// backend.read(now, period), then HAL -> I and AIW (forced addresses keep their values).
  void read(Duration now, Duration period);
  /// Q and AQW -> HAL (forces win; in the safe state every output its safe value), then
  /// backend.write(now, period).
  void write(Duration now, Duration period);

  /// When digital input `symbol` began the change the program last saw: the first read that
  /// differed from the old state, before its bounce and filter (a burst is one change while
  /// the old state does not return for two filter times). 0 before any change. The program
  /// sees the change a filter time or more later; this is when the contact moved. Throws
  /// ConfigError for a symbol that is not a bound digital input.
  Duration input_edge_time(std::string_view symbol) const;

  /// The axis as the program drives it (guarded: motion is dropped in the safe state).
  /// Throws ConfigError when `name` was not bound.
  hal::PulseAxis& axis(std::string_view name);
  const std::vector<std::string>& axis_names() const { return axis_names_; }

  /// Deceleration for the safe-state stop, mm/s². Default 2000: the ramp TIAN et al. 2023 §2.1 sizes
  /// the spreading drive for (about 495 mm/s reached in 0.25 s), so it is within what the
  /// axes are built for. Throws ConfigError when not > 0 or the axis is unknown.
  void set_stop_decel(double decel_mm_s2);
  void set_stop_decel(std::string_view axis, double decel_mm_s2);
  static constexpr double kDefaultStopDecelMmS2 = 2000.0;

  void enter_safe_state();  ///< latched; stops every axis (once per entry)
  void leave_safe_state();
  bool in_safe_state() const { return safe_; }

  hal::Status backend_status() const { return backend_.status(); }
  /// The operator's fault reset of the backend: deactivate() then activate() when it is in
  /// error (status.hpp: the only way out of `error`). Returns the status after.
  hal::Status reset_backend();

  hal::Backend& backend() { return backend_; }
  ProcessImage& image() { return image_; }

 private:
  struct DigitalIn {
    BitRef bit;
    hal::DigitalInput* device;
    Duration filter;
    std::string name;
    bool filtered = false;  ///< the state the program sees
    bool pending = false;   ///< the raw input has read !filtered since `since`
    Duration since{};
    bool raw = false;        ///< the last read
    bool differing = false;  ///< a change began at `first_differ` and has not been taken back
    Duration first_differ{}, agree_since{}, edge{};
  };
  struct AnalogIn {
    hal::Address address;
    hal::AnalogInput* device;
  };
  struct DigitalOut {
    BitRef bit;
    hal::DigitalOutput* device;
    bool safe;
  };
  struct AnalogOut {
    hal::Address address;
    hal::DataType type;
    hal::AnalogOutput* device;
    double safe;
  };

  GuardedAxis* find_axis(std::string_view name);

  hal::Backend& backend_;
  ProcessImage& image_;
  std::vector<DigitalIn> digital_in_;
  std::vector<AnalogIn> analog_in_;
  std::vector<DigitalOut> digital_out_;
  std::vector<AnalogOut> analog_out_;
  std::vector<std::string> axis_names_;
  std::vector<std::unique_ptr<GuardedAxis>> axes_;
  bool safe_ = false;
  bool first_read_ = true;
};

}  // namespace rowfeed::firmware
