#pragma once
// Test-only doubles: a clock that jumps to deadlines and a HAL backend made of maps of fake
// devices, recording what reached the "hardware" at each write().
#include <algorithm>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hal/backend.hpp"
#include "hal/symbol_table.hpp"

namespace rowfeed::firmware::test {

using hal::Duration;

class FakeClock final : public hal::Clock {
 public:
  Duration now() const override { return now_; }
  Duration wait_until(Duration deadline) override {
    ++waits;
    now_ = std::max(now_, deadline) + lateness;
    return now_;
  }
  void set(Duration t) { now_ = t; }
  Duration lateness{};  // added to every wait, as a real-time clock that wakes up late
  int waits = 0;

 private:
  Duration now_{};
};

struct FakeDigitalInput final : hal::DigitalInput {
  bool v = false;
  bool value() const override { return v; }
};
struct FakeDigitalOutput final : hal::DigitalOutput {
  bool requested = false;
  void set(bool on) override { requested = on; }
  bool value() const override { return requested; }
};
struct FakeAnalogInput final : hal::AnalogInput {
  double v = 0.0;
  double value() const override { return v; }
};
struct FakeAnalogOutput final : hal::AnalogOutput {
  double requested = 0.0;
  void set(double value) override { requested = value; }
  double value() const override { return requested; }
};

struct FakeAxis final : hal::PulseAxis {
  std::vector<std::string> log;
  double last_decel = 0.0;
  hal::AxisStatus st;
  void move_absolute(double, double, double) override { log.push_back("move_absolute"); }
  void move_relative(double, double, double) override { log.push_back("move_relative"); }
  void move_velocity(double, double) override { log.push_back("move_velocity"); }
  void stop(double decel_mm_s2) override {
    log.push_back("stop");
    last_decel = decel_mm_s2;
  }
  void home(double, double, double, double) override { log.push_back("home"); }
  void set_position(double) override { log.push_back("set_position"); }
  void reset_error() override { log.push_back("reset_error"); }
  hal::AxisStatus status() const override { return st; }
};

class FakeBackend final : public hal::Backend {
 public:
  template <class T>
  using Map = std::map<std::string, std::unique_ptr<T>, std::less<>>;

  hal::Status init() override { return status_; }
  hal::Status activate() override {
    ++activations;
    if (!stays_broken) status_ = hal::Status::good(hal::State::active);
    return status_;
  }
  hal::Status deactivate() override {
    ++deactivations;
    if (!stays_broken) status_ = hal::Status::good(hal::State::inactive);
    return status_;
  }
  hal::Status status() const override { return status_; }

  void read(Duration now, Duration) override {
    ++reads;
    if (on_read) on_read(now);
  }
  void write(Duration now, Duration) override {
    ++writes;
    std::map<std::string, bool> digital;
    for (const auto& [name, d] : dout) digital[name] = d->requested;
    std::map<std::string, double> analog;
    for (const auto& [name, a] : aout) analog[name] = a->requested;
    sent.push_back(Snapshot{now, std::move(digital), std::move(analog)});
    if (on_write) on_write(now);
  }

  hal::DigitalInput* digital_input(std::string_view s) override { return get(din, s); }
  hal::DigitalOutput* digital_output(std::string_view s) override { return get(dout, s); }
  hal::AnalogInput* analog_input(std::string_view s) override { return get(ain, s); }
  hal::AnalogOutput* analog_output(std::string_view s) override { return get(aout, s); }
  hal::PulseAxis* pulse_axis(std::string_view s) override { return get(axes, s); }

  void fail(hal::ErrorKind kind, std::string why) { status_ = hal::Status::bad(kind, std::move(why)); }
  void set_status(hal::Status s) { status_ = std::move(s); }

  /// One device per symbol of the table, in its area, plus the named axes.
  void populate(const hal::SymbolTable& table, const std::vector<std::string>& axis_names) {
    for (const auto& s : table.symbols()) {
      if (s.address.area == hal::Area::input) din[s.name] = std::make_unique<FakeDigitalInput>();
      if (s.address.area == hal::Area::output) dout[s.name] = std::make_unique<FakeDigitalOutput>();
      if (s.address.area == hal::Area::analog_input) ain[s.name] = std::make_unique<FakeAnalogInput>();
      if (s.address.area == hal::Area::analog_output) aout[s.name] = std::make_unique<FakeAnalogOutput>();
    }
    for (const auto& a : axis_names) axes[a] = std::make_unique<FakeAxis>();
  }

  struct Snapshot {
    Duration now;
    std::map<std::string, bool> digital;
    std::map<std::string, double> analog;
  };

  Map<FakeDigitalInput> din;
  Map<FakeDigitalOutput> dout;
  Map<FakeAnalogInput> ain;
  Map<FakeAnalogOutput> aout;
  Map<FakeAxis> axes;
  std::vector<Snapshot> sent;  // what each write() delivered
  std::function<void(Duration)> on_read;
  std::function<void(Duration)> on_write;
  bool stays_broken = false;  // deactivate/activate do not clear an error
  int reads = 0, writes = 0, activations = 0, deactivations = 0;

 private:
  template <class T>
  static T* get(Map<T>& m, std::string_view name) {
    auto it = m.find(name);
    return it == m.end() ? nullptr : it->second.get();
  }
  hal::Status status_ = hal::Status::good(hal::State::active);
};

/// A small table in the shape of config/symbols.json, plus marker/variable operands.
inline hal::SymbolTable test_symbols() {
  const auto j = nlohmann::json::parse(R"({"symbols": [
    {"name": "I_H_HOME",       "address": "I0.0",  "type": "BOOL"},
    {"name": "I_ROD_EXTENDED", "address": "I0.5",  "type": "BOOL"},
    {"name": "I_START",        "address": "I1.2",  "type": "BOOL"},
    {"name": "AI_ROD_MM",      "address": "AIW16", "type": "REAL", "unit": "mm"},
    {"name": "Q_ROD_EXTEND",   "address": "Q0.4",  "type": "BOOL", "safe": false},
    {"name": "Q_DRIVES_ENABLE","address": "Q0.6",  "type": "BOOL", "safe": false},
    {"name": "Q_LAMP_FAULT",   "address": "Q1.1",  "type": "BOOL", "safe": true},
    {"name": "AQ_SPEED_PCT",   "address": "AQW32", "type": "REAL", "unit": "%", "safe": 0},
    {"name": "AQ_VALVE_PCT",   "address": "AQW34", "type": "REAL", "unit": "%", "safe": 12.5},
    {"name": "M_AUTO",         "address": "M0.0",  "type": "BOOL"},
    {"name": "MW_COUNT",       "address": "MW40",  "type": "INT"},
    {"name": "MD_SPEED",       "address": "MD20",  "type": "REAL", "unit": "mm/s"},
    {"name": "VD_TOTAL",       "address": "VD200", "type": "DINT"}
  ]})");
  return hal::SymbolTable::from_json(j, "test_symbols");
}

inline hal::Address addr(std::string_view text) {
  std::string why;
  auto a = hal::parse_address(text, &why);
  if (!a) throw std::runtime_error("bad test address " + std::string(text) + ": " + why);
  return *a;
}

}  // namespace rowfeed::firmware::test
