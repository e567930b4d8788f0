#include "firmware/io_binding.hpp"

#include <algorithm>

#include "common/config_error.hpp"

namespace rowfeed::firmware {

// Forwards to the backend's axis; drops motion commands while the binding is safe.
class GuardedAxis final : public hal::PulseAxis {
 public:
  GuardedAxis(hal::PulseAxis& inner, const bool& safe) : inner_(inner), safe_(safe) {}

  void move_absolute(double target_mm, double speed_mm_s, double accel_mm_s2) override {
    if (!safe_) inner_.move_absolute(target_mm, speed_mm_s, accel_mm_s2);
  }
  void move_relative(double distance_mm, double speed_mm_s, double accel_mm_s2) override {
    if (!safe_) inner_.move_relative(distance_mm, speed_mm_s, accel_mm_s2);
  }
  void move_velocity(double speed_mm_s, double accel_mm_s2) override {
    if (!safe_) inner_.move_velocity(speed_mm_s, accel_mm_s2);
  }
  void stop(double decel_mm_s2) override { inner_.stop(decel_mm_s2); }
  void home(double speed_mm_s, double accel_mm_s2, double home_position_mm,
            double max_travel_mm) override {
    if (!safe_) inner_.home(speed_mm_s, accel_mm_s2, home_position_mm, max_travel_mm);
  }
  void set_position(double position_mm) override { inner_.set_position(position_mm); }
  void reset_error() override { inner_.reset_error(); }
  hal::AxisStatus status() const override { return inner_.status(); }

  void safe_stop() { inner_.stop(stop_decel_mm_s2); }
  double stop_decel_mm_s2 = IoBinding::kDefaultStopDecelMmS2;

 private:
  hal::PulseAxis& inner_;
  const bool& safe_;
};

IoBinding::IoBinding(hal::Backend& backend, ProcessImage& image, std::vector<std::string> axes)
    : backend_(backend), image_(image), axis_names_(std::move(axes)) {
  std::vector<std::string> missing;
  for (const hal::Symbol& s : image_.symbols().symbols()) {
    const bool is_bit = s.type == hal::DataType::BOOL && s.address.width == hal::Width::bit;
    switch (s.address.area) {
      case hal::Area::input:
        if (!is_bit) break;
        if (auto* d = backend_.digital_input(s.name)) {
          digital_in_.push_back({BitRef(image_, s.address), d, s.input_filter, s.name});
        } else {
          missing.push_back("digital input " + s.name + " (" + s.address.str() + ")");
        }
        break;
      case hal::Area::analog_input:
        if (auto* d = backend_.analog_input(s.name)) {
          analog_in_.push_back({s.address, d});
        } else {
          missing.push_back("analog input " + s.name + " (" + s.address.str() + ")");
        }
        break;
      case hal::Area::output:
        if (!is_bit) break;
        if (auto* d = backend_.digital_output(s.name)) {
          digital_out_.push_back({BitRef(image_, s.address), d, s.safe_value != 0.0});
        } else {
          missing.push_back("digital output " + s.name + " (" + s.address.str() + ")");
        }
        break;
      case hal::Area::analog_output:
        if (auto* d = backend_.analog_output(s.name)) {
          analog_out_.push_back({s.address, s.type, d, s.safe_value});
        } else {
          missing.push_back("analog output " + s.name + " (" + s.address.str() + ")");
        }
        break;
      case hal::Area::marker:
      case hal::Area::variable: break;
    }
  }
  for (const auto& name : axis_names_) {
    if (std::count(axis_names_.begin(), axis_names_.end(), name) > 1) {
      throw rowfeed::ConfigError("io binding: axis " + name + " listed twice");
    }
    if (auto* a = backend_.pulse_axis(name)) {
      axes_.push_back(std::make_unique<GuardedAxis>(*a, safe_));
    } else {
      missing.push_back("pulse axis " + name);
    }
  }
  if (!missing.empty()) {
    std::string msg = "io binding: the backend has no ";
    for (std::size_t i = 0; i < missing.size(); ++i) msg += (i ? ", " : "") + missing[i];
    throw rowfeed::ConfigError(msg);
  }
}

IoBinding::~IoBinding() = default;

Duration IoBinding::input_edge_time(std::string_view symbol) const {
  for (const auto& in : digital_in_)
    if (in.name == symbol) return in.edge;
  throw rowfeed::ConfigError("input_edge_time: '" + std::string(symbol) + "' is not a bound digital input");
}

void IoBinding::read(Duration now, Duration period) {
  backend_.read(now, period);
  for (auto& in : digital_in_) {
    const bool raw = in.device->value();
    if (first_read_ || raw == in.filtered) {
      if (raw != in.raw) in.agree_since = now;
      // Back to the old state for two filter times: what began was a glitch, not a change
      // (within a burst, the old state may come back for up to a filter time and more).
      if (in.differing && now - in.agree_since >= 2 * in.filter) in.differing = false;
      in.filtered = raw;
      in.pending = false;
    } else {
      if (!in.differing) {
        in.differing = true;
        in.first_differ = now;
      }
      if (!in.pending) {
        in.pending = true;
        in.since = now;
      }
    }
    if (in.pending && now - in.since >= in.filter) {
      in.filtered = raw;
      in.pending = false;
      in.differing = false;
      in.edge = in.first_differ;
    }
    in.raw = raw;
    in.bit.set(in.filtered);
  }
  first_read_ = false;
  for (const auto& in : analog_in_) image_.set_real(in.address, in.device->value());
}

void IoBinding::write(Duration now, Duration period) {
  for (const auto& out : digital_out_) out.device->set(safe_ ? out.safe : out.bit.get());
  for (const auto& out : analog_out_) {
    out.device->set(safe_ ? out.safe : image_.get_typed(out.address, out.type));
  }
  backend_.write(now, period);
}

GuardedAxis* IoBinding::find_axis(std::string_view name) {
  for (std::size_t i = 0; i < axis_names_.size(); ++i) {
    if (axis_names_[i] == name) return axes_[i].get();
  }
  return nullptr;
}

hal::PulseAxis& IoBinding::axis(std::string_view name) {
  if (auto* a = find_axis(name)) return *a;
  std::string bound;
  for (std::size_t i = 0; i < axis_names_.size(); ++i) bound += (i ? ", " : "") + axis_names_[i];
  throw rowfeed::ConfigError("io binding: axis " + std::string(name) + " is not bound (bound: " +
                         (bound.empty() ? "none" : bound) + ")");
}

void IoBinding::set_stop_decel(double decel_mm_s2) {
  if (!(decel_mm_s2 > 0.0)) throw rowfeed::ConfigError("io binding: stop deceleration must be > 0 mm/s2");
  for (auto& a : axes_) a->stop_decel_mm_s2 = decel_mm_s2;
}

void IoBinding::set_stop_decel(std::string_view axis_name, double decel_mm_s2) {
  if (!(decel_mm_s2 > 0.0)) throw rowfeed::ConfigError("io binding: stop deceleration must be > 0 mm/s2");
  axis(axis_name);  // throws when unknown
  find_axis(axis_name)->stop_decel_mm_s2 = decel_mm_s2;
}

void IoBinding::enter_safe_state() {
  if (safe_) return;
  safe_ = true;
  for (auto& a : axes_) a->safe_stop();
}

void IoBinding::leave_safe_state() { safe_ = false; }

hal::Status IoBinding::reset_backend() {
  if (backend_.status().state == hal::State::error || !backend_.status().ok()) {
    backend_.deactivate();
    backend_.activate();
  }
  return backend_.status();
}

}  // namespace rowfeed::firmware
