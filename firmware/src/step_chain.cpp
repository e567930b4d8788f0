#include "firmware/step_chain.hpp"

#include <cstdio>

#include "common/config_error.hpp"

namespace rowfeed::firmware {
namespace {

std::string format_ms(Duration d) {
  char buf[48];
  if (d.count() % 1'000'000 == 0) {
    std::snprintf(buf, sizeof buf, "%lld ms", static_cast<long long>(d.count() / 1'000'000));
  } else {
    std::snprintf(buf, sizeof buf, "%.3f ms", static_cast<double>(d.count()) * 1e-6);
  }
  return buf;
}

void run(const std::function<void()>& f) {
  if (f) f();
}

}  // namespace

StepChain::StepChain(std::string name) : name_(std::move(name)) {}

void StepChain::check_step(int step, const char* what) const {
  if (step < 0 || static_cast<std::size_t>(step) >= steps_.size()) {
    throw rowfeed::ConfigError("step chain " + name_ + ": " + what + " step id " +
                           std::to_string(step) + " does not exist (" +
                           std::to_string(steps_.size()) + " steps)");
  }
}

int StepChain::add_step(std::string name, StepActions actions, Duration supervision,
                        std::string alarm, std::string alarm_text) {
  if (step_id(name) >= 0) {
    throw rowfeed::ConfigError("step chain " + name_ + ": duplicate step name " + name);
  }
  if (supervision < Duration::zero()) {
    throw rowfeed::ConfigError("step chain " + name_ + ": step " + name +
                           " supervision must be >= 0 (0 = none)");
  }
  if (alarm.empty()) alarm = name_ + "." + name + ".SUPERVISION";
  if (alarm_text.empty() && supervision > Duration::zero()) {
    alarm_text = "step " + name + " of " + name_ + " active longer than " + format_ms(supervision);
  }
  steps_.push_back(Step{std::move(name), std::move(actions), supervision, std::move(alarm),
                        std::move(alarm_text)});
  outgoing_.emplace_back();
  return static_cast<int>(steps_.size()) - 1;
}

void StepChain::add_transition(int from, int to, std::vector<Term> terms, std::string label) {
  check_step(from, "transition from");
  check_step(to, "transition to");
  if (label.empty()) {
    label = steps_[static_cast<std::size_t>(from)].name + " -> " +
            steps_[static_cast<std::size_t>(to)].name;
  }
  for (const auto& t : terms) {
    if (!t.value) {
      throw rowfeed::ConfigError("step chain " + name_ + ": transition " + label + " term '" +
                             t.label + "' has no condition");
    }
  }
  outgoing_[static_cast<std::size_t>(from)].push_back(static_cast<int>(transitions_.size()));
  transitions_.push_back(Transition{from, to, std::move(terms), std::move(label)});
}

void StepChain::set_initial(int step) {
  check_step(step, "initial");
  initial_ = step;
  if (entered_ < 0) active_ = step;
}

int StepChain::step_id(std::string_view name) const {
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    if (steps_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool StepChain::ready(const Transition& t) const {
  for (const auto& term : t.terms) {
    if (!term.value()) return false;
  }
  return true;
}

void StepChain::update(Duration now, Duration /*period*/, AlarmList& alarms) {
  if (steps_.empty()) throw rowfeed::ConfigError("step chain " + name_ + " has no steps");
  if (pending_) {
    if (entered_ >= 0) {
      const Step& old = steps_[static_cast<std::size_t>(entered_)];
      run(old.actions.exit);
      if (old.supervision > Duration::zero()) alarms.clear(old.alarm);
    }
    entered_ = active_;
    entered_at_ = now;
    supervision_raised_ = false;
    pending_ = false;
    ready_ = -1;
    next_requested_ = false;
    run(steps_[static_cast<std::size_t>(active_)].actions.entry);
  }
  const Step& step = steps_[static_cast<std::size_t>(active_)];
  elapsed_ = now - entered_at_;
  run(step.actions.active);

  if (step.supervision > Duration::zero() && elapsed_ > step.supervision && !supervision_raised_) {
    alarms.raise(step.alarm, step.alarm_text, now);
    supervision_raised_ = true;
  }

  int first_ready = -1;
  for (int t : outgoing_[static_cast<std::size_t>(active_)]) {
    if (ready(transitions_[static_cast<std::size_t>(t)])) {
      first_ready = t;
      break;
    }
  }
  if (first_ready < 0) {
    ready_ = -1;
    next_requested_ = false;
    return;
  }
  const bool fire = !single_step_ || (first_ready == ready_ && next_requested_);
  if (!fire) {
    if (first_ready != ready_) next_requested_ = false;
    ready_ = first_ready;
    return;
  }
  active_ = transitions_[static_cast<std::size_t>(first_ready)].to;
  pending_ = true;
  elapsed_ = Duration::zero();
  ready_ = -1;
  next_requested_ = false;
  last_fired_ = first_ready;
  ++fired_;
}

void StepChain::set_single_step(bool on) {
  single_step_ = on;
  next_requested_ = false;
  if (!on) ready_ = -1;
}

void StepChain::next() {
  if (single_step_ && ready_ >= 0) next_requested_ = true;
}

void StepChain::reset() { jump(initial_); }

void StepChain::jump(int step) {
  check_step(step, "jump to");
  active_ = step;
  pending_ = true;
  elapsed_ = Duration::zero();
  ready_ = -1;
  next_requested_ = false;
}

std::vector<StepChain::TermState> StepChain::why() const {
  std::vector<TermState> out;
  if (steps_.empty()) return out;
  for (int t : outgoing_[static_cast<std::size_t>(active_)]) {
    const Transition& tr = transitions_[static_cast<std::size_t>(t)];
    if (tr.terms.empty()) out.push_back(TermState{tr.label, "(always)", true});
    for (const auto& term : tr.terms) out.push_back(TermState{tr.label, term.label, term.value()});
  }
  return out;
}

}  // namespace rowfeed::firmware
