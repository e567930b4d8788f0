#include "hal/sim/sim_backend.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <utility>

#include "common/json_reader.hpp"
#include "sim_backend_detail.hpp"

namespace rowfeed::hal::sim {

// ---- the plant's signals ------------------------------------------------------------------

namespace {

struct SensorSignal {
  const char* name;
  bool plant::Sensors::*field;
};
constexpr SensorSignal kSensors[] = {
    {"h_home", &plant::Sensors::h_home},
    {"h_end", &plant::Sensors::h_end},
    {"v_home", &plant::Sensors::v_home},
    {"v_low", &plant::Sensors::v_low},
    {"rod_retracted", &plant::Sensors::rod_retracted},
    {"rod_extended", &plant::Sensors::rod_extended},
    {"spread_gathered", &plant::Sensors::spread_gathered},
    {"spread_open", &plant::Sensors::spread_open},
    {"tray_present", &plant::Sensors::tray_present},
    {"tray_indexed", &plant::Sensors::tray_indexed},
};

struct PanelSignal {
  const char* name;
  bool Panel::*field;
};
constexpr PanelSignal kPanelButtons[] = {
    {"panel.start", &Panel::start},
    {"panel.stop", &Panel::stop},
    {"panel.estop_ok", &Panel::estop_ok},
    {"panel.reset", &Panel::reset},
};
constexpr PanelSignal kPanelLamps[] = {
    {"panel.lamp_run", &Panel::lamp_run},
    {"panel.lamp_fault", &Panel::lamp_fault},
};

struct AnalogSignal {
  const char* name;
  double plant::Sensors::*field;
  const char* unit;
};
constexpr AnalogSignal kAnalogSensors[] = {
    {"rod_pot_mm", &plant::Sensors::rod_pot_mm, "mm"},
};

struct CommandSignal {
  const char* name;
  bool plant::MachineCommands::*field;
};
constexpr CommandSignal kCommands[] = {
    {"rod_extend", &plant::MachineCommands::rod_extend},
    {"rod_retract", &plant::MachineCommands::rod_retract},
    {"drives_enabled", &plant::MachineCommands::drives_enabled},
    {"tray_advance", &plant::MachineCommands::tray_advance},
};

struct AxisSignal {
  const char* name;
  std::int64_t plant::MachineCommands::*steps;
  double plant::MachineCommands::*offset;
  double (plant::MachineParams::*steps_per_mm)() const;
};
constexpr AxisSignal kAxes[] = {
    {"horizontal", &plant::MachineCommands::horizontal_steps, &plant::MachineCommands::horizontal_offset_steps,
     &plant::MachineParams::horizontal_steps_per_mm},
    {"vertical", &plant::MachineCommands::vertical_steps, &plant::MachineCommands::vertical_offset_steps,
     &plant::MachineParams::vertical_steps_per_mm},
    {"spread", &plant::MachineCommands::spread_steps, &plant::MachineCommands::spread_offset_steps,
     &plant::MachineParams::spread_steps_per_mm},
};

constexpr const char* kConstFalse = "const.false";
constexpr const char* kConstTrue = "const.true";
constexpr const char* kNone = "none";

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

const char* area_letter(Area a) {
  switch (a) {
    case Area::input: return "I";
    case Area::output: return "Q";
    case Area::marker: return "M";
    case Area::variable: return "V";
    case Area::analog_input: return "AI";
    case Area::analog_output: return "AQ";
  }
  return "?";
}

}  // namespace

SignalNames SimBackend::signal_names() {
  SignalNames n;
  for (const auto& s : kSensors) n.inputs.emplace_back(s.name);
  for (const auto& s : kPanelButtons) n.inputs.emplace_back(s.name);
  n.inputs.emplace_back(kConstFalse);
  n.inputs.emplace_back(kConstTrue);
  for (const auto& s : kAnalogSensors) n.analog_inputs.emplace_back(s.name);
  for (const auto& s : kCommands) n.outputs.emplace_back(s.name);
  for (const auto& s : kPanelLamps) n.outputs.emplace_back(s.name);
  n.outputs.emplace_back(kNone);
  n.analog_outputs.emplace_back(kNone);
  for (const auto& s : kAxes) n.axes.emplace_back(s.name);
  return n;
}

// ---- construction and configuration -------------------------------------------------------

SimBackend::SimBackend(const hal::SymbolTable& symbols, const nlohmann::json& sim_config, plant::World& world,
                       std::string origin)
    : symbols_(symbols), config_(sim_config), origin_(std::move(origin)), world_(world) {}

SimBackend::~SimBackend() = default;

namespace {

// A mapped symbol (an entry of section `sec`): must exist, sit in `area`, and the value must
// be a string (the plant signal); returns the symbol and sets `signal`.
const Symbol& symbol_for(const SymbolTable& symbols, const JsonReader& sec, const std::string& name,
                         const nlohmann::json& v, Area area, std::string& signal) {
  const Symbol* s = symbols.find(name);
  if (!s) {
    std::string near = join(symbols.nearest(name));
    sec.fail(name, "no symbol '" + name + "' in the symbol table" +
                       (near.empty() ? std::string{} : "; nearest: " + near));
  }
  if (s->address.area != area)
    sec.fail(name, "symbol " + name + " is at " + s->address.str() + ", not in the " + area_letter(area) +
                       " area");
  if (!v.is_string()) sec.fail(name, "expected a plant signal name (string), got " + v.dump());
  signal = v.get<std::string>();
  return *s;
}

[[noreturn]] void unknown_signal(const JsonReader& at, const std::string& key, const std::string& sig,
                                 const char* kind, const std::vector<std::string>& known) {
  at.fail(key, "unknown plant signal '" + sig + "'; " + kind + " are: " + join(known));
}

}  // namespace

void SimBackend::configure() {
  JsonReader r(config_, origin_);
  r.check_keys({"inputs", "analog_inputs", "outputs", "analog_outputs", "axes", "max_pulse_rate_hz",
                "plant_substep_us"});
  configure_substep(r);
  std::set<std::string> mapped;
  if (auto sec = r.sub("inputs")) configure_inputs(*sec, mapped);
  if (auto sec = r.sub("analog_inputs")) configure_analog_inputs(*sec, mapped);
  if (auto sec = r.sub("outputs")) configure_outputs(*sec, mapped);
  if (auto sec = r.sub("analog_outputs")) configure_analog_outputs(*sec, mapped);
  check_every_symbol_mapped(r, mapped);
  r.read_positive("max_pulse_rate_hz", max_pulse_rate_hz_, "Hz");
  if (auto sec = r.sub("axes")) configure_axes(*sec);
}

void SimBackend::configure_substep(JsonReader& r) {
  double us = to_seconds(kDefaultSubstep) * 1e6;
  const bool given = r.read("plant_substep_us", us, 1.0, 1000.0, "us");
  // The default is checked too: a stiffer machine.json can put it past the limit.
  const double stable_s = world_.machine().stable_substep_s();
  if (us * 1e-6 > kMaxSubstepOfStable * stable_s) {
    char msg[240];
    std::snprintf(msg, sizeof msg, "%g us%s is above %.1f of the belt axes' stability limit %.0f us (at most %.0f us)",
                  us, given ? "" : " (the default)", kMaxSubstepOfStable, stable_s * 1e6,
                  std::floor(kMaxSubstepOfStable * stable_s * 1e6));
    r.fail("plant_substep_us", msg);
  }
  substep_ = Duration{std::llround(us * 1e3)};  // the plant clock's whole nanoseconds
}

void SimBackend::configure_inputs(JsonReader& sec, std::set<std::string>& mapped) {
  const SignalNames names = signal_names();
  for (const auto& [name, v] : sec.entries()) {
    std::string sig;
    const Symbol& s = symbol_for(symbols_, sec, name, *v, Area::input, sig);
    if (s.type != DataType::BOOL) sec.fail(name, "symbol " + name + " must be BOOL");
    auto p = std::make_unique<InputPoint>();
    p->symbol = name;
    p->source.name = sig;
    bool found = false;
    for (const auto& ss : kSensors)
      if (sig == ss.name) {
        p->source.kind = Source::Kind::sensor;
        p->source.sensor = ss.field;
        found = true;
      }
    for (const auto& ps : kPanelButtons)
      if (sig == ps.name) {
        p->source.kind = Source::Kind::panel;
        p->source.panel = ps.field;
        found = true;
      }
    if (sig == kConstFalse || sig == kConstTrue) {
      p->source.kind = Source::Kind::constant;
      p->source.constant = sig == kConstTrue;
      found = true;
    }
    if (!found) unknown_signal(sec, name, sig, "inputs", names.inputs);
    mapped.insert(name);
    inputs_.push_back(std::move(p));
  }
}

void SimBackend::configure_analog_inputs(JsonReader& sec, std::set<std::string>& mapped) {
  const SignalNames names = signal_names();
  for (const auto& [name, v] : sec.entries()) {
    std::string sig;
    const Symbol& s = symbol_for(symbols_, sec, name, *v, Area::analog_input, sig);
    const AnalogSignal* as = nullptr;
    for (const auto& x : kAnalogSensors)
      if (sig == x.name) as = &x;
    if (!as) unknown_signal(sec, name, sig, "analog inputs", names.analog_inputs);
    if (!s.unit.empty() && s.unit != as->unit)
      sec.fail(name, "symbol " + name + " is in " + s.unit + " but " + sig + " is in " + as->unit);
    auto p = std::make_unique<AnalogInputPoint>();
    p->symbol = name;
    p->signal = sig;
    p->field = as->field;
    mapped.insert(name);
    analog_inputs_.push_back(std::move(p));
  }
}

void SimBackend::configure_outputs(JsonReader& sec, std::set<std::string>& mapped) {
  const SignalNames names = signal_names();
  std::map<std::string, std::string> driven;  // plant signal -> symbol
  for (const auto& [name, v] : sec.entries()) {
    std::string sig;
    const Symbol& s = symbol_for(symbols_, sec, name, *v, Area::output, sig);
    if (s.type != DataType::BOOL) sec.fail(name, "symbol " + name + " must be BOOL");
    auto p = std::make_unique<OutputPoint>();
    p->symbol = name;
    p->safe = s.safe_value != 0.0;
    p->sink.name = sig;
    bool found = sig == kNone;
    for (const auto& cs : kCommands)
      if (sig == cs.name) {
        p->sink.kind = Sink::Kind::command;
        p->sink.command = cs.field;
        found = true;
      }
    for (const auto& ps : kPanelLamps)
      if (sig == ps.name) {
        p->sink.kind = Sink::Kind::panel;
        p->sink.panel = ps.field;
        found = true;
      }
    if (!found) unknown_signal(sec, name, sig, "outputs", names.outputs);
    if (sig != kNone) {
      auto [it, fresh] = driven.emplace(sig, name);
      if (!fresh) sec.fail(name, "plant signal '" + sig + "' is already driven by " + it->second);
    }
    p->requested = p->delivered = p->safe;
    mapped.insert(name);
    outputs_.push_back(std::move(p));
  }
}

void SimBackend::configure_analog_outputs(JsonReader& sec, std::set<std::string>& mapped) {
  const SignalNames names = signal_names();
  for (const auto& [name, v] : sec.entries()) {
    std::string sig;
    const Symbol& s = symbol_for(symbols_, sec, name, *v, Area::analog_output, sig);
    if (sig != kNone) unknown_signal(sec, name, sig, "analog outputs", names.analog_outputs);
    auto p = std::make_unique<AnalogOutputPoint>();
    p->symbol = name;
    p->safe = p->requested = p->delivered = s.safe_value;
    mapped.insert(name);
    analog_outputs_.push_back(std::move(p));
  }
}

// Every I / Q / AI / AQ symbol needs a wire in simulation.
void SimBackend::check_every_symbol_mapped(const JsonReader& r, const std::set<std::string>& mapped) const {
  const std::pair<Area, const char*> areas[] = {{Area::input, "inputs"},
                                                {Area::output, "outputs"},
                                                {Area::analog_input, "analog_inputs"},
                                                {Area::analog_output, "analog_outputs"}};
  for (const auto& [area, key] : areas) {
    for (const Symbol* s : symbols_.in_area(area)) {
      if (!mapped.count(s->name))
        r.fail(std::string(key) + "." + s->name,
               "symbol " + s->name + " (" + s->address.str() + ") has no entry; map it to a plant "
               "signal (" + (area == Area::input ? "or const.false" : "or none") + ")");
    }
  }
}

void SimBackend::configure_axes(JsonReader& sec) {
  const SignalNames names = signal_names();
  std::map<std::string, std::string> used;  // plant axis -> config axis
  for (const auto& [name, v] : sec.entries()) {
    JsonReader ax(*v, sec.where(name));
    ax.check_keys({"plant", "max_speed_mm_s", "max_accel_mm_s2", "reference"});
    std::string plant_axis;
    ax.required("plant").read("plant", plant_axis);
    const AxisSignal* as = nullptr;
    for (const auto& x : kAxes)
      if (plant_axis == x.name) as = &x;
    if (!as) unknown_signal(ax, "plant", plant_axis, "axes", names.axes);
    auto [it, fresh] = used.emplace(plant_axis, name);
    if (!fresh) ax.fail("plant", "plant axis '" + plant_axis + "' is already axis " + it->second);
    AxisLimits lim;
    ax.required("max_speed_mm_s").read_positive("max_speed_mm_s", lim.max_speed_mm_s, "mm/s");
    ax.required("max_accel_mm_s2").read_positive("max_accel_mm_s2", lim.max_accel_mm_s2, "mm/s^2");
    lim.pulses_per_mm = (world_.machine().params().*(as->steps_per_mm))();
    if (!(lim.pulses_per_mm > 0.0) || !std::isfinite(lim.pulses_per_mm))
      ax.fail("plant", "the machine's steps per mm for '" + plant_axis + "' is not > 0");
    if (lim.max_speed_mm_s * lim.pulses_per_mm > max_pulse_rate_hz_)
      ax.fail("max_speed_mm_s", std::to_string(lim.max_speed_mm_s) + " mm/s at " +
                                    std::to_string(lim.pulses_per_mm) + " pulses/mm exceeds max_pulse_rate_hz " +
                                    std::to_string(max_pulse_rate_hz_));
    auto a = std::make_unique<Axis>(name, lim);
    a->plant_axis = plant_axis;
    a->steps = as->steps;
    a->offset = as->offset;
    std::string ref;
    if (ax.read("reference", ref)) {
      std::vector<std::string> sensors;
      for (const auto& ss : kSensors) {
        sensors.emplace_back(ss.name);
        if (ref == ss.name) a->reference = ss.field;
      }
      if (!a->reference) unknown_signal(ax, "reference", ref, "sensors", sensors);
      for (const auto& ip : inputs_)
        if (ip->source.kind == Source::Kind::sensor && ip->source.sensor == a->reference)
          a->reference_holds.push_back(ip.get());
    }
    a->latched = a->gen.status();
    axes_.push_back(std::move(a));
  }
}

Status SimBackend::init() {
  if (configured_) return status_;
  try {
    configure();
  } catch (const ConfigError& e) {
    inputs_.clear();
    analog_inputs_.clear();
    outputs_.clear();
    analog_outputs_.clear();
    axes_.clear();
    status_ = Status::bad(ErrorKind::config, e.what());
    return status_;
  }
  configured_ = true;
  deliver_outputs(true);
  status_ = Status::good(State::inactive);
  return status_;
}

Status SimBackend::activate() {
  if (!configured_) {
    if (status_.state == State::error) return status_;
    return Status{status_.state, ErrorKind::config, "activate() needs a successful init()"};
  }
  if (status_.state == State::error) return status_;  // deactivate() first: a fault reset
  status_ = Status::good(State::active);
  return status_;
}

Status SimBackend::deactivate() {
  if (!configured_) return status_;
  for (auto& o : outputs_) o->requested = o->safe;
  for (auto& o : analog_outputs_) o->requested = o->safe;
  deliver_outputs(true);
  stop_axes();
  status_ = Status::good(State::inactive);
  return status_;
}

Status SimBackend::status() const { return status_; }

void SimBackend::fail(ErrorKind kind, std::string why) {
  if (!configured_) return;
  deliver_outputs(true);
  stop_axes();
  status_ = Status::bad(kind, std::move(why));
}

void SimBackend::stop_axes() {
  for (auto& a : axes_) {
    a->queue.clear();
    a->gen.stop(t_, a->gen.limits().max_accel_mm_s2);
  }
}

// ---- the scan -----------------------------------------------------------------------------

bool SimBackend::read_source(const Source& s) const {
  switch (s.kind) {
    case Source::Kind::sensor: return world_.machine().state().sensors.*(s.sensor);
    case Source::Kind::panel: return panel_.*(s.panel);
    case Source::Kind::constant: return s.constant;
  }
  return false;
}

bool SimBackend::reference_of(const Axis& a) const {
  if (!a.reference) return false;
  for (const InputPoint* ip : a.reference_holds)
    if (ip->hold) return *ip->hold;
  return world_.machine().state().sensors.*(a.reference);
}

void SimBackend::read(Duration /*now*/, Duration /*period*/) {
  if (!configured_ || status_.state == State::error) return;
  if (observer_) observer_->enter(SimPhase::read);
  const plant::Sensors& sens = world_.machine().state().sensors;
  for (auto& i : inputs_) i->latched = i->hold ? *i->hold : read_source(i->source);
  for (auto& i : analog_inputs_) i->latched = i->hold ? *i->hold : sens.*(i->field);
  for (auto& a : axes_) a->latched = a->gen.status();
  if (observer_) observer_->enter(SimPhase::outside);
}

void SimBackend::deliver_outputs(bool safe) {
  for (auto& o : outputs_) {
    o->delivered = safe ? o->safe : o->requested;
    switch (o->sink.kind) {
      case Sink::Kind::command: cmd_.*(o->sink.command) = o->delivered; break;
      case Sink::Kind::panel: panel_.*(o->sink.panel) = o->delivered; break;
      case Sink::Kind::none: break;
    }
  }
  for (auto& o : analog_outputs_) o->delivered = safe ? o->safe : o->requested;
}

void SimBackend::write(Duration now, Duration period) {
  if (!configured_) return;
  if (observer_) observer_->enter(SimPhase::write);
  const bool active = status_.state == State::active;
  deliver_outputs(!active);
  for (auto& a : axes_) {
    if (active) a->apply(t_);
    else a->queue.clear();
  }
  if (period > Duration::zero()) {
    if (observer_) advance_observed(now, period);
    else advance(now, period);
  }
  if (observer_) observer_->enter(SimPhase::outside);
}

void SimBackend::advance(Duration now, Duration period) {
  const Duration end = std::max(t_, now) + period;
  // Nothing moving and nothing commanded to move: the scan's sub-steps would only move the
  // clocks, so they are run as one batch (whole sub-steps only).
  const bool pulses_still = std::all_of(axes_.begin(), axes_.end(), [](const auto& a) { return a->gen.idle(); });
  if (pulses_still && (end - t_) % substep_ == Duration::zero()) {
    for (auto& a : axes_) {
      cmd_.*(a->steps) = a->gen.advance_to(t_);
      cmd_.*(a->offset) = 0.0;
    }
    if (world_.quiescent(cmd_)) {
      const auto n = static_cast<int>((end - t_) / substep_);
      world_.idle(to_seconds(substep_), n);
      t_ = end;
      substeps_ += static_cast<std::uint64_t>(n);
      for (auto& a : axes_) a->gen.advance_to(t_);
      return;
    }
  }
  while (t_ < end) {
    const Duration dt = std::min(substep_, end - t_);
    t_ += dt;
    for (auto& a : axes_) a->advance(t_, cmd_);
    world_.step(to_seconds(dt), cmd_);
    ++substeps_;
    for (auto& a : axes_)
      if (a->gen.seeking()) a->gen.reference(t_, reference_of(*a));
  }
}

// advance() with the observer told of every part (kept apart so that the plain loop has no
// calls in it).
void SimBackend::advance_observed(Duration now, Duration period) {
  const Duration end = std::max(t_, now) + period;
  while (t_ < end) {
    const Duration dt = std::min(substep_, end - t_);
    t_ += dt;
    observer_->enter(SimPhase::pulses);
    for (auto& a : axes_) a->advance(t_, cmd_);
    observer_->enter(SimPhase::machine);
    world_.machine().step(to_seconds(dt), cmd_);
    observer_->enter(SimPhase::scoring);
    world_.observe(to_seconds(dt));
    ++substeps_;
    observer_->enter(SimPhase::pulses);
    for (auto& a : axes_)
      if (a->gen.seeking()) a->gen.reference(t_, reference_of(*a));
  }
}

// ---- lookups ------------------------------------------------------------------------------

namespace {
template <class P>
P* find_point(const std::vector<std::unique_ptr<P>>& v, std::string_view symbol) {
  for (const auto& p : v)
    if (p->symbol == symbol) return p.get();
  return nullptr;
}
}  // namespace

DigitalInput* SimBackend::digital_input(std::string_view symbol) {
  return find_point(inputs_, symbol);
}
DigitalOutput* SimBackend::digital_output(std::string_view symbol) {
  return find_point(outputs_, symbol);
}
AnalogInput* SimBackend::analog_input(std::string_view symbol) {
  return find_point(analog_inputs_, symbol);
}
AnalogOutput* SimBackend::analog_output(std::string_view symbol) {
  return find_point(analog_outputs_, symbol);
}
PulseAxis* SimBackend::pulse_axis(std::string_view axis) {
  for (const auto& a : axes_)
    if (a->name == axis) return a.get();
  return nullptr;
}
const PulseGenerator* SimBackend::generator(std::string_view axis) const {
  for (const auto& a : axes_)
    if (a->name == axis) return &a->gen;
  return nullptr;
}

void SimBackend::unknown(std::string_view what, std::string_view name) const {
  std::string msg = "sim backdoor: no " + std::string(what) + " '" + std::string(name) + "'";
  if (!configured_) msg += " (the backend is not initialised)";
  const std::string near = join(symbols_.nearest(name));
  if (!near.empty()) msg += "; nearest symbols: " + near;
  throw ConfigError(msg);
}

SimBackend::InputPoint& SimBackend::input_point(std::string_view symbol) const {
  if (auto* p = find_point(inputs_, symbol)) return *p;
  unknown("digital input", symbol);
}
SimBackend::AnalogInputPoint& SimBackend::analog_input_point(std::string_view symbol) const {
  if (auto* p = find_point(analog_inputs_, symbol)) return *p;
  unknown("analog input", symbol);
}
SimBackend::OutputPoint& SimBackend::output_point(std::string_view symbol) const {
  if (auto* p = find_point(outputs_, symbol)) return *p;
  unknown("digital output", symbol);
}
SimBackend::AnalogOutputPoint& SimBackend::analog_output_point(std::string_view symbol) const {
  if (auto* p = find_point(analog_outputs_, symbol)) return *p;
  unknown("analog output", symbol);
}

bool* SimBackend::panel_button(std::string_view name) {
  for (const auto& b : kPanelButtons) {
    const std::string_view full = b.name;
    if (name == full || name == full.substr(6)) return &(panel_.*(b.field));
  }
  return nullptr;
}

}  // namespace rowfeed::hal::sim
