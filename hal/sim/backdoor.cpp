#include "hal/sim/backdoor.hpp"

#include <utility>

#include "common/config_error.hpp"
#include "sim_backend_detail.hpp"

namespace rowfeed::hal::sim {

void SimBackdoor::set_panel(std::string_view button, bool value) {
  bool* b = b_.panel_button(button);
  if (!b)
    throw ConfigError("sim backdoor: no panel button '" + std::string(button) +
                      "'; buttons are: start, stop, reset, estop_ok");
  *b = value;
}

void SimBackdoor::hold_input(std::string_view symbol, bool value) {
  b_.input_point(symbol).hold = value;
}

void SimBackdoor::hold_analog(std::string_view symbol, double value) {
  b_.analog_input_point(symbol).hold = value;
}

void SimBackdoor::release(std::string_view symbol) {
  for (auto& p : b_.inputs_)
    if (p->symbol == symbol) {
      p->hold.reset();
      return;
    }
  for (auto& p : b_.analog_inputs_)
    if (p->symbol == symbol) {
      p->hold.reset();
      return;
    }
  b_.unknown("input", symbol);
}

void SimBackdoor::release_all() {
  for (auto& p : b_.inputs_) p->hold.reset();
  for (auto& p : b_.analog_inputs_) p->hold.reset();
}

bool SimBackdoor::input(std::string_view symbol) const { return b_.input_point(symbol).latched; }

double SimBackdoor::analog_input(std::string_view symbol) const {
  return b_.analog_input_point(symbol).latched;
}

bool SimBackdoor::output(std::string_view symbol) const {
  return b_.output_point(symbol).delivered;
}

double SimBackdoor::analog_output(std::string_view symbol) const {
  return b_.analog_output_point(symbol).delivered;
}

void SimBackdoor::inject(const plant::FaultSpec& fault) { b_.machine().inject(fault); }

void SimBackdoor::inject(std::string_view spec) { inject(plant::FaultSpec::parse(spec)); }

void SimBackdoor::fail_link(ErrorKind kind, std::string why) { b_.fail(kind, std::move(why)); }

}  // namespace rowfeed::hal::sim
