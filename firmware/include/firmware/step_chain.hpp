#pragma once
/// \file An SFC-like step chain (S7-GRAPH style): one active step per chain, alternative
/// branches tried in the order added, step actions on entry / while active / on exit, a step
/// time and a supervision time per step, single-step (operator "fire") mode.
///
/// Scan order inside update():
///   1. if the step changed since the last update (first update, a fired transition, jump(),
///      reset()): exit action of the step last entered, then entry action of the new one; the
///      step time restarts at this scan's `now`;
///   2. active action of the current step; step time = now - entry time;
///   3. supervision: step time > supervision (if set) raises the step's alarm, once per
///      activation; leaving the step clears it (it stays listed until acknowledged);
///   4. transitions out of the step in the order added; the first whose terms are all true
///      fires (single-step mode: only if next() was called since it became ready). The new
///      step is active() at once; its entry runs at the next update.
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "firmware/alarms.hpp"
#include "hal/clock.hpp"

namespace rowfeed::firmware {

using hal::Duration;

/// One AND term of a transition, named so the operator can see which one holds it up.
struct Term {
  std::string label;
  std::function<bool()> value;
};

/// Step actions; any may be empty.
struct StepActions {
  std::function<void()> entry, active, exit;
};

class StepChain {
 public:
  struct Step {
    std::string name;
    StepActions actions;
    Duration supervision{};  ///< 0 = none
    std::string alarm;       ///< alarm name raised on supervision
    std::string alarm_text;
  };
  struct Transition {
    int from = 0;
    int to = 0;
    std::vector<Term> terms;  ///< empty = always true
    std::string label;        ///< "from -> to" when not given
  };
  struct TermState {
    std::string transition, term;
    bool value = false;
  };

  explicit StepChain(std::string name);

  /// Returns the step id (0, 1, ...). The first step added is the initial one. `alarm`
  /// defaults to "<chain>.<step>.SUPERVISION" and the text to one naming step, chain and time.
  /// Throws ConfigError on a duplicate step name or a negative supervision.
  int add_step(std::string name, StepActions actions = {}, Duration supervision = Duration::zero(),
               std::string alarm = {}, std::string alarm_text = {});
  /// Throws ConfigError on an unknown step id or a term without a condition.
  void add_transition(int from, int to, std::vector<Term> terms, std::string label = {});
  void set_initial(int step);

  /// One scan, see the file comment. `period` is unused: step time comes from `now`.
  void update(Duration now, Duration period, AlarmList& alarms);

  void set_single_step(bool on);
  bool single_step() const { return single_step_; }
  /// Operator "fire": lets the transition now waiting fire at the next update. Ignored when
  /// none is waiting (a press does not carry over to a transition not yet ready).
  void next();
  /// Back to the initial step: exit of the current and entry of the initial step run at the
  /// next update.
  void reset();
  /// Make `step` active (exit/entry run at the next update, also when it is the same step).
  void jump(int step);

  int active() const { return active_; }
  const std::string& active_name() const { return steps_.at(static_cast<std::size_t>(active_)).name; }
  /// Time since the active step's entry, as of the last update; 0 after a change until the
  /// next update.
  Duration elapsed() const { return elapsed_; }
  bool is_active(int step) const { return active_ == step; }
  int step_id(std::string_view name) const;  ///< -1 if none
  std::string_view name() const { return name_; }
  const std::vector<Step>& steps() const { return steps_; }
  const std::vector<Transition>& transitions() const { return transitions_; }

  /// Every term of every transition out of the active step, evaluated now, in order.
  /// A transition without terms shows one term "(always)" = true.
  std::vector<TermState> why() const;
  /// Single-step mode: a transition is ready and waits for next().
  bool transition_ready() const { return single_step_ && ready_ >= 0; }
  std::size_t transitions_fired() const { return fired_; }
  /// Index into transitions() of the last one fired, -1 before any.
  int last_fired() const { return last_fired_; }

 private:
  void check_step(int step, const char* what) const;
  bool ready(const Transition& t) const;

  std::string name_;
  std::vector<Step> steps_;
  std::vector<Transition> transitions_;
  std::vector<std::vector<int>> outgoing_;  // transition indices per step, in order added
  int initial_ = 0;
  int active_ = 0;
  int entered_ = -1;  // step whose entry ran and whose exit has not
  bool pending_ = true;
  Duration entered_at_{};
  Duration elapsed_{};
  bool supervision_raised_ = false;
  bool single_step_ = false;
  bool next_requested_ = false;
  int ready_ = -1;  // transition waiting in single-step mode
  int last_fired_ = -1;
  std::size_t fired_ = 0;
};

}  // namespace rowfeed::firmware
