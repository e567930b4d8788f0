#pragma once
/// \file The simulation backend: the HAL devices wired to a simulated plant::Machine.
///
/// The map (config/sim.json) names, for each symbol, the plant signal behind it:
///   {"inputs":         {"I_H_HOME": "h_home", "I_START": "panel.start", ...},
///    "analog_inputs":  {"AI_ROD_MM": "rod_pot_mm"},
///    "outputs":        {"Q_ROD_EXTEND": "rod_extend", "Q_LAMP_RUN": "panel.lamp_run", ...},
///    "analog_outputs": {},
///    "axes": {"horizontal": {"plant": "horizontal", "max_speed_mm_s": 1000,
///                            "max_accel_mm_s2": 5000, "reference": "h_home"}, ...},
///    "max_pulse_rate_hz": 100000,
///    "plant_substep_us": 250}
/// Every I / Q / AI / AQ symbol of the table needs an entry ("const.false" / "const.true"
/// for an input with nothing behind it, "none" for an output that drives nothing).
/// signal_names() lists what the plant offers.
///
/// Time: the plant keeps its own clock. write(now, period) advances it to
/// max(plant time, now) + period in fixed sub-steps; with a SimClock that is exactly `period`.
/// The pulse generators (the PLC's PTO) are evaluated at the end of each sub-step and the
/// reference (RPS) inputs sampled from the plant after it.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hal/backend.hpp"
#include "hal/sim/pulse_generator.hpp"
#include "hal/symbol_table.hpp"
#include "plant/machine.hpp"
#include "plant/world.hpp"

namespace rowfeed {
class JsonReader;
}

namespace rowfeed::hal::sim {

/// The operator panel: push buttons and lamps, plain state (no plant model behind it).
struct Panel {
  bool start = false;     ///< NO push button, true while pressed
  bool stop = false;      ///< NO push button
  bool estop_ok = true;   ///< NC E-stop loop: false = E-stop pressed
  bool reset = false;     ///< NO push button
  bool lamp_run = false;  ///< as last written
  bool lamp_fault = false;
};

/// Plant signal names a map may use, by kind.
struct SignalNames {
  std::vector<std::string> inputs, analog_inputs, outputs, analog_outputs, axes;
};

class SimBackdoor;

/// The parts of a scan the sim backend does, for a profiler outside the simulation (`rowfeed
/// bench scan --profile`): the backend tells it where it is and never reads a clock itself.
enum class SimPhase {
  outside,  ///< back to the caller (the firmware)
  read,     ///< latching the sensors and the axis status
  write,    ///< delivering the outputs and the queued axis commands
  pulses,   ///< the pulse generators and the reference switch, per sub-step
  machine,  ///< plant::Machine sub-steps
  scoring,  ///< plant::SeedlingHandling following the seedlings
};
class SimPhaseObserver {
 public:
  virtual ~SimPhaseObserver() = default;
  virtual void enter(SimPhase phase) = 0;
};

class SimBackend : public hal::Backend {
 public:
  /// `sim_config`: the map above. `world`: the simulated machine with its seedlings, which
  /// write() advances (it outlives the backend). `origin` names the config in error
  /// messages; every mapping error is reported by init().
  SimBackend(const hal::SymbolTable& symbols, const nlohmann::json& sim_config, plant::World& world,
             std::string origin = "sim config");
  ~SimBackend() override;
  SimBackend(const SimBackend&) = delete;
  SimBackend& operator=(const SimBackend&) = delete;

  /// Checks the whole map; on a problem: State::error, ErrorKind::config, the message names
  /// the config key ("sim config: inputs.I_H_HOME: unknown plant signal 'h_hom' ...").
  Status init() override;
  Status activate() override;
  /// Outputs to their safe values, requested values too; every axis ramps to a stop at its
  /// maximum acceleration. Leaves `error` (not a config error) for `inactive`.
  Status deactivate() override;
  Status status() const override;

  /// Latch the plant's sensors (with the backdoor's holds) and the axis status. In `error`
  /// the inputs keep their last values.
  void read(Duration now, Duration period) override;
  /// Active: deliver the outputs and the queued axis commands; otherwise safe outputs and
  /// queued commands dropped. Then advance the plant.
  void write(Duration now, Duration period) override;

  DigitalInput* digital_input(std::string_view symbol) override;
  DigitalOutput* digital_output(std::string_view symbol) override;
  AnalogInput* analog_input(std::string_view symbol) override;
  AnalogOutput* analog_output(std::string_view symbol) override;
  PulseAxis* pulse_axis(std::string_view axis) override;

  plant::Machine& machine() { return world_.machine(); }
  const plant::MachineState& state() const { return world_.machine().state(); }
  const Panel& panel() const { return panel_; }
  /// Plant time, advanced by write().
  Duration plant_time() const { return t_; }
  /// The plant's fixed step ("plant_substep_us", kDefaultSubstep when absent); set by init().
  Duration substep() const { return substep_; }
  /// 0.25 ms: within 0.01 mm and 0.1 ms of 0.01 ms sub-steps over a whole cycle
  /// (tests/plant/test_fast_plant.cpp), half of the default axes' stability limit.
  static constexpr Duration kDefaultSubstep = std::chrono::microseconds{250};
  /// "plant_substep_us" is refused above this fraction of plant::Machine::stable_substep_s():
  /// past ~0.6 of it a whole cycle leaves the 0.01 mm of the fine-step reference (0.35 ms on
  /// the default axes, whose limit is 0.48 ms).
  static constexpr double kMaxSubstepOfStable = 0.6;
  /// Sub-steps run since construction.
  std::uint64_t substeps() const { return substeps_; }
  /// nullptr (the default): no calls.
  void set_phase_observer(SimPhaseObserver* observer) { observer_ = observer; }
  /// The pulse generator behind a configured axis (nullptr if none): for tools and tests.
  const PulseGenerator* generator(std::string_view axis) const;

  static SignalNames signal_names();

  // Implementation types, public so that the .cpp's helpers can name them.
  struct Source;
  struct Sink;
  struct InputPoint;
  struct AnalogInputPoint;
  struct OutputPoint;
  struct AnalogOutputPoint;
  struct Axis;

 private:
  friend class SimBackdoor;
  // configure() and its parts; each throws ConfigError naming origin_ and the key.
  void configure();
  void configure_substep(JsonReader& r);
  void configure_inputs(JsonReader& section, std::set<std::string>& mapped);
  void configure_analog_inputs(JsonReader& section, std::set<std::string>& mapped);
  void configure_outputs(JsonReader& section, std::set<std::string>& mapped);
  void configure_analog_outputs(JsonReader& section, std::set<std::string>& mapped);
  void check_every_symbol_mapped(const JsonReader& top, const std::set<std::string>& mapped) const;
  void configure_axes(JsonReader& section);
  bool read_source(const Source& s) const;
  bool reference_of(const Axis& a) const;
  void deliver_outputs(bool safe);
  void advance(Duration now, Duration period);
  void advance_observed(Duration now, Duration period);
  void stop_axes();
  // Backdoor operations (throw ConfigError on an unknown name).
  InputPoint& input_point(std::string_view symbol) const;
  AnalogInputPoint& analog_input_point(std::string_view symbol) const;
  OutputPoint& output_point(std::string_view symbol) const;
  AnalogOutputPoint& analog_output_point(std::string_view symbol) const;
  bool* panel_button(std::string_view name);
  void fail(ErrorKind kind, std::string why);
  [[noreturn]] void unknown(std::string_view what, std::string_view name) const;

  hal::SymbolTable symbols_;
  nlohmann::json config_;
  std::string origin_;
  Duration substep_ = kDefaultSubstep;
  plant::World& world_;
  Panel panel_;
  plant::MachineCommands cmd_;
  Status status_;
  bool configured_ = false;
  Duration t_{0};
  std::uint64_t substeps_ = 0;
  double max_pulse_rate_hz_ = 100000.0;
  SimPhaseObserver* observer_ = nullptr;

  std::vector<std::unique_ptr<InputPoint>> inputs_;
  std::vector<std::unique_ptr<AnalogInputPoint>> analog_inputs_;
  std::vector<std::unique_ptr<OutputPoint>> outputs_;
  std::vector<std::unique_ptr<AnalogOutputPoint>> analog_outputs_;
  std::vector<std::unique_ptr<Axis>> axes_;
};

}  // namespace rowfeed::hal::sim
