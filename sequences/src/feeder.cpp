#include "sequences/feeder.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "sequences/actions.hpp"

namespace rowfeed::sequences {

using firmware::Term;
using namespace std::chrono_literals;

namespace {
// The layer's logger (created by the tools with the level from the command line).
void log_warn(const std::string& what) {
  if (auto l = spdlog::get("sequences")) l->warn(what);
}
void log_info(const std::string& what) {
  if (auto l = spdlog::get("sequences")) l->info(what);
}
// An axis whose pulses say "arrived" must see its switch within this time.
constexpr Duration kDisagreeDelay = 30ms;
constexpr const char* kVLost =
    "vertical axis raised by its pulses but I_V_HOME is open: lost steps or switch fault";
constexpr const char* kVStuck =
    "vertical axis lowered by its pulses but I_V_HOME is still closed: the carriage did not move or the switch sticks";
// The push rod's end switches sit at the ends of its 50 mm stroke; the potentiometer must
// read within this band of a closed one (it reads the same rod, unfiltered).
constexpr double kRodFullStrokeMm = 50.0, kRodSwitchBandMm = 5.0;
}  // namespace

const char* to_string(Mode m) {
  switch (m) {
    case Mode::automatic:
      return "auto";
    case Mode::single_cycle:
      return "single";
    case Mode::step:
      return "step";
    case Mode::manual:
      return "manual";
  }
  return "?";
}

FeederProgram::FeederProgram(Recipe recipe, firmware::ProcessImage& image, firmware::IoBinding& io,
                             firmware::AlarmList& alarms, int trays_to_run)
    : recipe_(std::move(recipe)),
      image_(image),
      io_(io),
      alarms_(alarms),
      trays_to_run_(trays_to_run),
      horizontal_(io.axis("horizontal")),
      vertical_(io.axis("vertical")),
      spread_(io.axis("spread")),
      homing_(HomingPlan::feeder_default(), image, io, alarms),
      chain_("feeder"),
      rod_extend_(image.bit("Q_ROD_EXTEND")),
      rod_retract_(image.bit("Q_ROD_RETRACT")),
      drives_enable_(image.bit("Q_DRIVES_ENABLE")),
      tray_advance_(image.bit("Q_TRAY_ADVANCE")),
      lamp_run_(image.bit("Q_LAMP_RUN")),
      lamp_fault_(image.bit("Q_LAMP_FAULT")),
      h_home_(image.bit("I_H_HOME")),
      v_home_(image.bit("I_V_HOME")),
      rod_retracted_(image.bit("I_ROD_RETRACTED")),
      rod_extended_(image.bit("I_ROD_EXTENDED")),
      gathered_(image.bit("I_SPREAD_GATHERED")),
      spread_open_(image.bit("I_SPREAD_OPEN")),
      tray_present_(image.bit("I_TRAY_PRESENT")),
      tray_indexed_(image.bit("I_TRAY_INDEXED")),
      start_button_(image.bit("I_START")),
      stop_button_(image.bit("I_STOP")),
      estop_ok_(image.bit("I_ESTOP_OK")),
      reset_button_(image.bit("I_RESET")),
      h_end_(image.bit("I_H_END")),
      v_low_(image.bit("I_V_LOW")),
      rod_mm_(image.real("AI_ROD_MM")) {
  h_motion_ = recipe_.at_rate(recipe_.horizontal, recipe_.horizontal_limit);
  v_motion_ = recipe_.at_rate(recipe_.vertical, recipe_.vertical_limit);
  s_motion_ = recipe_.at_rate(recipe_.spread, recipe_.spread_limit);
  for (const AxisHoming& a : homing_.plan().axes) {
    if (a.release_mm <= 0.0) continue;
    const std::string initial(1, static_cast<char>(std::toupper(static_cast<unsigned char>(a.axis.front()))));
    cams_.push_back({&io.axis(a.axis), image.bit(a.home_switch), a.home_switch, initial + "_LOST_STEPS", a.direction,
                     a.reference_mm, a.release_mm, a.release_tolerance_run_mm, a.close_tolerance_run_mm});
  }
  retain_.declare("recipe", recipe_source_);
  retain_.declare("tray", counters_.trays);
  retain_.declare("row", row_);
  retain_.declare("row_in_flight", row_in_flight_);
  retain_.declare("rows_done", counters_.rows);
  retain_.declare("rows_interrupted", counters_.interrupted_rows);
  retain_.declare("late_cycles", counters_.late_cycles);
  retain_.declare("tray_changes", counters_.tray_changes);
  retain_.declare("changing_tray", changing_tray_);
  retain_.declare("tray_change_phase", tray_change_);
  build();
}

void FeederProgram::warm_restart(const std::string& image) {
  retain_.restore(image);
  if (tray_change_ < TrayChange::leaving || tray_change_ > TrayChange::next)
    throw firmware::RetainError("retained tray_change_phase: " + std::to_string(tray_change_) + " is not a phase");
  if (row_ < 0 || row_ >= recipe_.rows || counters_.trays < 0)
    throw firmware::RetainError("retained tray " + std::to_string(counters_.trays) + " row " + std::to_string(row_) +
                                ": not a row of this recipe (" + std::to_string(recipe_.rows) + " rows)");
  finished_ = trays_to_run_ > 0 && counters_.trays >= trays_to_run_;
  recovering_ = row_in_flight_;
  resumed_change_ = changing_tray_;
}

void FeederProgram::advance_row() {
  row_in_flight_ = false;
  ++row_;
  if (row_ >= recipe_.rows) {
    ++counters_.trays;
    row_ = 0;
    if (trays_to_run_ > 0 && counters_.trays >= trays_to_run_) finished_ = true;
  }
}

void FeederProgram::start_tray_change() {
  changing_tray_ = true;
  tray_change_ = TrayChange::leaving;
  tray_advance_.set(true);
}

void FeederProgram::give_up_row_in_flight() {
  // The needles are retracted and the arm is up (homed): what the row still held has gone
  // where the plant put it. A last row whose tray change had not begun starts it now.
  recovering_ = false;
  ++counters_.interrupted_rows;
  const bool last_row = row_ + 1 >= recipe_.rows;
  const bool more = trays_to_run_ == 0 || counters_.trays + 1 < trays_to_run_;
  if (last_row && more && !changing_tray_ && counters_.tray_changes == counters_.trays) start_tray_change();
  row_events_.push_back({RowEvent::Kind::interrupted, counters_.trays, row_, now_});
  advance_row();
}

void FeederProgram::set_mode(Mode m) {
  mode_ = m;
  chain_.set_single_step(m == Mode::step);
}

std::string FeederProgram::jog(const std::string& axis, double distance_mm) {
  if (mode_ != Mode::manual) return "jog needs manual mode (now " + std::string(to_string(mode_)) + ")";
  if (alarms_.any_active()) return "jog refused: an alarm is active";
  if (!chain_.is_active(idle_step_) && !chain_.is_active(ready_step_))
    return "jog refused: the sequence is in " + chain_.active_name();
  hal::PulseAxis* a = axis == "horizontal" ? &horizontal_
                      : axis == "vertical" ? &vertical_
                      : axis == "spread"   ? &spread_
                                           : nullptr;
  if (!a) return "unknown axis '" + axis + "' (horizontal, vertical, spread)";
  drives_enable_.set(true);
  a->move_relative(distance_mm, 50.0, 500.0);  // jog speed: slow enough to watch
  return {};
}

void FeederProgram::raise(const std::string& name, const std::string& text) {
  alarms_.raise(name, text, now_);
}

void FeederProgram::supervise(firmware::TON& timer, hal::PulseAxis& axis, bool switch_disagrees,
                              const char* alarm, const char* text) {
  // The axis has finished the move it was given (status fresh since the command) and its
  // switch says otherwise, for longer than a contact bounce: the pulses lie.
  const auto s = axis.status();
  if (timer(now_ > issued_ && s.done && !s.busy && switch_disagrees, kDisagreeDelay, now_))
    raise(alarm, text);
}

void FeederProgram::build() {
  // An axis status is fresh only from the scan after the command went out (it is written
  // at the end of the scan that issued it and read back at the start of the next).
  auto done = [this](hal::PulseAxis& a) {
    return [this, &a] {
      const auto s = a.status();
      return now_ > issued_ && s.done && !s.busy;
    };
  };
  auto sec = [](double s) { return hal::from_seconds(s); };
  const Duration move_sv = sec(recipe_.move_supervision_s);
  const Duration rod_sv = sec(recipe_.rod_supervision_s);

  idle_step_ = chain_.add_step("IDLE");
  chain_.set_initial(idle_step_);
  const auto homing = homing_.build(chain_);
  ready_step_ = chain_.add_step("READY");
  const int check =
      chain_.add_step("CHECK_TRAY", {}, hal::from_seconds(recipe_.tray_change_supervision_s), "TRAY_MISSING",
                      "no tray indexed under the arm: after a change, I_TRAY_PRESENT must see the gap between trays and the next tray, then I_TRAY_INDEXED close");
  const int to_row = chain_.add_step(
      "TO_ROW",
      act(
          [this] {
            issued_ = now_;
            // The cycle timer: each row has a slot one period after the last; a row that cannot
            // start in its slot starts at once and counts as late.
            const Duration period = hal::from_seconds(recipe_.cycle_period_s());
            Duration late{};
            if (!have_slot_) {
              slot_ = now_;
              have_slot_ = true;
            } else {
              const Duration due = slot_ + period;
              late = now_ > due ? now_ - due : Duration::zero();
              slot_ = std::max(due, now_);
              if (late > 2ms) ++counters_.late_cycles;
            }
            row_in_flight_ = true;
            current_ = CycleRecord{counters_.trays, row_, now_, {}, late, std::move(between_rows_)};
            between_rows_.clear();
            horizontal_.move_absolute(recipe_.first_row_x_mm + row_ * recipe_.row_pitch_mm,
                                      h_motion_.speed_mm_s, h_motion_.accel_mm_s2);
          },
          [this] {
            // Plausibility: at a tray row by its pulses, the home switch must have let go.
            supervise(h_disagree_, horizontal_, h_home_.get(), "H_LOST_STEPS",
                      "horizontal axis at the tray row by its pulses but I_H_HOME is still closed: the "
                      "carriage did not move");
            supervise(
                spread_disagree_, spread_, !gathered_.get(), "SPREAD_LOST_STEPS",
                "claws gathered by their pulses but I_SPREAD_GATHERED is open: lost steps or switch fault");
          }),
      move_sv, "H_MOVE_TIMEOUT", "horizontal axis did not reach the tray row / claws did not gather");
  const int lower = chain_.add_step(
      "LOWER",
      act(
          [this] {
            issued_ = now_;
            vertical_.move_absolute(recipe_.pick_position_mm(), v_motion_.speed_mm_s, v_motion_.accel_mm_s2);
          },
          [this] { supervise(v_disagree_, vertical_, v_home_.get(), "V_LOST_STEPS", kVStuck); }),
      move_sv, "V_MOVE_TIMEOUT", "vertical axis did not reach position C");
  const int grip = chain_.add_step("GRIP",
                                   act(
                                       [this] {
                                         issued_ = now_;
                                         rod_extend_.set(true);
                                       },
                                       {}, [this] { rod_extend_.set(false); }),
                                   rod_sv, "ROD_EXTEND_TIMEOUT", "push rod did not reach its grip stroke");
  const int hold = chain_.add_step("HOLD");
  const int rise = chain_.add_step(
      "RISE",
      act(
          [this] {
            issued_ = now_;
            vertical_.move_absolute(0.0, v_motion_.speed_mm_s, v_motion_.accel_mm_s2);
          },
          [this] { supervise(v_disagree_, vertical_, !v_home_.get(), "V_LOST_STEPS", kVLost); }),
      move_sv, "V_MOVE_TIMEOUT", "vertical axis did not rise to B");
  const int back = chain_.add_step(
      "RETURN",
      act(
          [this] {
            issued_ = now_;
            horizontal_.move_absolute(0.0, h_motion_.speed_mm_s, h_motion_.accel_mm_s2);
            // The arm has left the tray with its last row: change trays while it drops.
            const bool last_row = row_ + 1 >= recipe_.rows;
            const bool more = trays_to_run_ == 0 || counters_.trays + 1 < trays_to_run_;
            if (last_row && more) start_tray_change();
            spread_.move_absolute((recipe_.claws - 1) * (recipe_.cup_pitch_mm - recipe_.tray_pitch_mm),
                                  s_motion_.speed_mm_s, s_motion_.accel_mm_s2);
          },
          [this] {
            supervise(h_disagree_, horizontal_, !h_home_.get(), "H_LOST_STEPS",
                      "horizontal axis at A by its pulses but I_H_HOME is open: lost steps or switch fault");
            supervise(spread_disagree_, spread_, !spread_open_.get(), "SPREAD_LOST_STEPS",
                      "claws spread by their pulses but I_SPREAD_OPEN is open: lost steps or switch fault");
          }),
      move_sv, "H_MOVE_TIMEOUT", "arm did not return to A with the claws spread");
  const int lower_drop = chain_.add_step(
      "LOWER_DROP",
      act(
          [this] {
            issued_ = now_;
            vertical_.move_absolute(recipe_.drop_height_mm, v_motion_.speed_mm_s, v_motion_.accel_mm_s2);
          },
          [this] { supervise(v_disagree_, vertical_, v_home_.get(), "V_LOST_STEPS", kVStuck); }),
      move_sv, "V_MOVE_TIMEOUT", "vertical axis did not reach the drop position");
  const int release =
      chain_.add_step("RELEASE",
                      act(
                          [this] {
                            issued_ = now_;
                            rod_retract_.set(true);
                          },
                          {}, [this] { rod_retract_.set(false); }),
                      rod_sv, "ROD_RETRACT_TIMEOUT", "push rod did not retract (I_ROD_RETRACTED)");
  const int drop_dwell = chain_.add_step("DROP_DWELL");
  const int gather = chain_.add_step(
      "GATHER",
      act(
          [this] {
            issued_ = now_;
            // The claws gather while the arm rises and travels to the next row; LOWER waits for them.
            spread_.move_absolute(0.0, s_motion_.speed_mm_s, s_motion_.accel_mm_s2);
            vertical_.move_absolute(0.0, v_motion_.speed_mm_s, v_motion_.accel_mm_s2);
          },
          [this] { supervise(v_disagree_, vertical_, !v_home_.get(), "V_LOST_STEPS", kVLost); }),
      move_sv, "V_MOVE_TIMEOUT", "arm did not rise after the drop");
  const int row_done = chain_.add_step("ROW_DONE", act([this] {
                                         ++counters_.rows;
                                         if (mode_ == Mode::single_cycle) stopping_ = true;
                                         current_.end = now_;
                                         cycles_.push_back(current_);
                                         row_events_.push_back({RowEvent::Kind::done, counters_.trays, row_, now_});
                                         advance_row();
                                       }));
  wait_step_ = chain_.add_step("WAIT_CYCLE");

  // IDLE -> homing -> READY
  // A move a previous program began (a restart) runs to its end before homing commands
  // another: reversing an arm in full descent at the homing's acceleration would carry it
  // far past its target.
  chain_.add_transition(idle_step_, homing.first,
                        {{"start", [this] { return running_; }},
                         {"axes at rest", [this] {
                            return !horizontal_.status().busy && !vertical_.status().busy && !spread_.status().busy;
                          }}});
  chain_.add_transition(homing.last, ready_step_, {{"homed", [this] { return homing_.homed(); }}});
  chain_.add_transition(ready_step_, check,
                        {{"running", [this] { return running_ && !finished_; }},
                         {"row in flight given up", [this] { return !recovering_; }},
                         {"I_SPREAD_GATHERED", [this] { return gathered_.get(); }},
                         {"I_V_HOME", [this] { return v_home_.get(); }}});
  chain_.add_transition(check, to_row,
                        {{"tray changed", [this] { return !changing_tray_; }},
                         {"I_TRAY_PRESENT", [this] { return tray_present_.get(); }},
                         {"I_TRAY_INDEXED", [this] { return tray_indexed_.get(); }}});
  chain_.add_transition(to_row, lower,
                        {{"horizontal done", done(horizontal_)},
                         {"not I_H_HOME", [this] { return !h_home_.get(); }},
                         {"spread done", done(spread_)},
                         {"I_SPREAD_GATHERED", [this] { return gathered_.get(); }}});
  chain_.add_transition(lower, grip,
                        {{"vertical done", done(vertical_)}, {"not I_V_HOME", [this] { return !v_home_.get(); }}});
  chain_.add_transition(grip, hold, {{"AI_ROD_MM >= stroke", [this] {
                                        return rod_mm_.get() >=
                                                   recipe_.rod_stroke_mm() - recipe_.rod_coast_mm ||
                                               rod_extended_.get();
                                      }}});
  chain_.add_transition(
      hold, rise,
      {{"grip dwell", [this] { return chain_.elapsed() >= hal::from_seconds(recipe_.grip_dwell_s); }}});
  chain_.add_transition(rise, back,
                        {{"vertical done", done(vertical_)}, {"I_V_HOME", [this] { return v_home_.get(); }}});
  chain_.add_transition(back, lower_drop,
                        {{"horizontal done", done(horizontal_)},
                         {"spread done", done(spread_)},
                         {"I_H_HOME", [this] { return h_home_.get(); }},
                         {"I_SPREAD_OPEN", [this] { return spread_open_.get(); }}});
  chain_.add_transition(lower_drop, release,
                        {{"vertical done", done(vertical_)}, {"not I_V_HOME", [this] { return !v_home_.get(); }}});
  chain_.add_transition(release, drop_dwell, {{"I_ROD_RETRACTED", [this] { return rod_retracted_.get(); }}});
  chain_.add_transition(
      drop_dwell, gather,
      {{"drop dwell", [this] { return chain_.elapsed() >= hal::from_seconds(recipe_.drop_dwell_s); }}});
  chain_.add_transition(gather, row_done,
                        {{"vertical done", done(vertical_)}, {"I_V_HOME", [this] { return v_home_.get(); }}});
  // Alternative branches out of ROW_DONE, in priority order.
  chain_.add_transition(row_done, ready_step_, {{"finished", [this] { return finished_; }}});
  chain_.add_transition(
      row_done, ready_step_,
      {{"stop or single cycle", [this] { return stopping_ || mode_ == Mode::single_cycle; }}});
  chain_.add_transition(row_done, wait_step_, {{"next row", [] { return true; }}});
  chain_.add_transition(
      wait_step_, ready_step_,
      {{"stop or single cycle", [this] { return stopping_ || mode_ == Mode::single_cycle; }}});
  chain_.add_transition(
      wait_step_, check,
      {{"cycle timer", [this] { return now_ >= slot_ + hal::from_seconds(recipe_.cycle_period_s()); }}});
}

void FeederProgram::record_step_time(Duration now) {
  const int active = chain_.active();
  if (active != last_step_) {
    if (last_step_ >= 0) {
      // Time spent between rows (waiting for the slot or for a tray) belongs to the next row.
      const std::string& name = chain_.steps()[static_cast<std::size_t>(last_step_)].name;
      auto& into =
          (name == "WAIT_CYCLE" || name == "CHECK_TRAY" || name == "READY") ? between_rows_ : current_.step_s;
      into[name] += hal::to_seconds(now - step_entered_);
    }
    last_step_ = active;
    step_entered_ = now;
  }
}

void FeederProgram::watch_cam(CamWatch& c) {
  const double away_mm = -c.direction * c.axis->status().commanded_position_mm;
  c.history[c.scans++ % c.history.size()] = {now_, away_mm};
  const bool closed = c.home.get();
  const bool edge = closed != c.was_closed;
  c.was_closed = closed;
  if (!edge || !running_ || !homing_.homed()) return;
  // The contact moved after the read before the one that first saw it: the count at that
  // earlier read is the most it can be held to (lenient by one scan's travel). A move older
  // than the history (scans far shorter than the filter) is not placed: no guess.
  const Duration moved = io_.input_edge_time(c.symbol);
  const std::size_t kept = std::min(c.scans, c.history.size());
  if (c.history[(c.scans - kept) % c.history.size()].first >= moved) return;
  double at_mm = 0.0;
  for (std::size_t i = c.scans - kept; i < c.scans; ++i) {
    const auto& [t, mm] = c.history[i % c.history.size()];
    if (t < moved) at_mm = mm;
  }
  char text[220];
  if (!closed && at_mm > c.release_mm + c.tolerance_mm) {
    std::snprintf(text, sizeof text,
                  "%s let go at %.2f mm by the pulses, past where it does (%.2f + %.2f mm): the drive does not "
                  "follow its pulses",
                  c.symbol.c_str(), at_mm, c.release_mm, c.tolerance_mm);
    raise(c.alarm, text);
  } else if (closed && at_mm < c.reference_mm - c.tolerance_close_mm) {
    std::snprintf(text, sizeof text,
                  "%s closed at %.2f mm by the pulses, short of where it does (%.2f - %.2f mm): the drive does not "
                  "follow its pulses",
                  c.symbol.c_str(), at_mm, c.reference_mm, c.tolerance_close_mm);
    raise(c.alarm, text);
  }
}

void FeederProgram::monitor() {
  for (CamWatch& c : cams_) watch_cam(c);
  // Overtravel limits are never reached in operation: one closing stops the machine. One
  // found closed at the first scan (an axis that coasted or sank onto it while no program
  // ran) is not watched until the homing, which drives both axes away from their limits, is
  // done: its contact bounces as the axis leaves it.
  if (!overtravel_primed_) {
    overtravel_primed_ = true;
    h_end_unwatched_ = h_end_.get();
    v_low_unwatched_ = v_low_.get();
    if (h_end_unwatched_ || v_low_unwatched_)
      log_warn(std::string("at start an overtravel limit is closed:") + (h_end_unwatched_ ? " I_H_END" : "") +
               (v_low_unwatched_ ? " I_V_LOW" : "") + "; homing moves off it");
  }
  if (homing_.homed()) h_end_unwatched_ = v_low_unwatched_ = false;
  if (h_end_edge_(h_end_.get()) && !h_end_unwatched_)
    raise("H_OVERTRAVEL", "horizontal far-end overtravel limit I_H_END closed");
  if (v_low_edge_(v_low_.get()) && !v_low_unwatched_)
    raise("V_OVERTRAVEL", "vertical lower overtravel limit I_V_LOW closed");
  const double rod = rod_mm_.get();
  char text[160];
  if (rod_retracted_disagree_(rod_retracted_.get() && rod > kRodSwitchBandMm, kDisagreeDelay, now_)) {
    std::snprintf(text, sizeof text, "I_ROD_RETRACTED is closed but AI_ROD_MM reads %.1f mm: switch or potentiometer fault", rod);
    raise("ROD_SENSOR_DISAGREE", text);
  }
  if (rod_extended_disagree_(rod_extended_.get() && rod < kRodFullStrokeMm - kRodSwitchBandMm, kDisagreeDelay, now_)) {
    std::snprintf(text, sizeof text, "I_ROD_EXTENDED is closed but AI_ROD_MM reads %.1f mm: switch or potentiometer fault", rod);
    raise("ROD_SENSOR_DISAGREE", text);
  }
  // Running, READY waits for the arm raised and the claws gathered; they were, at the end of
  // the last row (its transitions), so a wait beyond the move supervision is a fault.
  const bool waiting = chain_.is_active(ready_step_) && running_ && !finished_ && !in_fault_ &&
                       !(gathered_.get() && v_home_.get());
  if (ready_wait_(waiting, hal::from_seconds(recipe_.move_supervision_s), now_))
    raise("NOT_AT_HOME", std::string("running, but ") + (v_home_.get() ? "" : "I_V_HOME is open (arm not raised) ") +
                             (gathered_.get() ? "" : "I_SPREAD_GATHERED is open (claws not gathered) ") +
                             "for longer than the move supervision");
}

void FeederProgram::update(Duration now, Duration period) {
  now_ = now;
  homing_.set_now(now);

  const bool start = start_edge_(start_button_.get()) || start_request_;
  const bool stop = stop_edge_(stop_button_.get()) || stop_request_;
  const bool reset = reset_edge_(reset_button_.get()) || reset_request_;
  start_request_ = stop_request_ = reset_request_ = false;

  if (!estop_ok_.get())
    raise("ESTOP", "emergency stop: the E-stop chain is open (I_ESTOP_OK)");
  else if (alarms_.is_active("ESTOP"))
    alarms_.clear("ESTOP");

  if (alarms_.any_active() || in_fault_) {
    if (!in_fault_) {
      // Stop where we are: outputs to their safe state this very scan; the position is no
      // longer trusted, so the machine must be homed again after the reset.
      in_fault_ = true;
      io_.enter_safe_state();
      if (auto a = alarms_.first_active())
        log_warn("alarm " + a->name + " at " + std::to_string(hal::to_seconds(now)) + " s in step " +
                 chain_.active_name() + ": " + a->text);
      for (auto* q : {&rod_extend_, &rod_retract_, &drives_enable_, &tray_advance_}) q->set(false);
      running_ = stopping_ = changing_tray_ = false;
      homing_.clear();
      have_slot_ = false;
      chain_.jump(idle_step_);
    }
    // Supervision and disagreement alarms describe a step that is no longer active.
    for (const auto& a : std::vector<firmware::Alarm>(alarms_.list()))
      if (a.active && a.name != "ESTOP" && a.name != "HAL_FAULT" && a.name != "SCAN_WATCHDOG")
        alarms_.clear(a.name);
    if (reset) {
      alarms_.acknowledge_all();
      if (!alarms_.any_active()) {
        in_fault_ = false;
        io_.leave_safe_state();
      }
    }
    lamp_run_.set(false);
    lamp_fault_.set(true);
    return;
  }

  if (start && mode_ != Mode::manual) {
    running_ = true;
    stopping_ = false;
  }
  if (stop) {
    stopping_ = true;
    if (chain_.is_active(ready_step_) || chain_.is_active(idle_step_)) running_ = false;
  }
  if (chain_.is_active(ready_step_) && stopping_) {
    running_ = false;
    stopping_ = false;
  }
  if (changing_tray_ && (running_ || !resumed_change_)) {
    // The changer runs beside the sequence: the old tray leaves the stop, the gap between
    // trays passes the present sensor, the next tray covers it and runs on to the stop.
    // (After a warm restart the output is set again: outputs are not retained.)
    tray_advance_.set(true);
    if (tray_change_ == TrayChange::leaving && !tray_indexed_.get()) tray_change_ = TrayChange::left;
    if (tray_change_ == TrayChange::left && !tray_present_.get()) tray_change_ = TrayChange::gap;
    if (tray_change_ == TrayChange::gap && tray_present_.get()) {
      tray_change_ = TrayChange::next;
      next_tray_at_ = now;
    }
    // Taken up after a restart: once the old tray has left the stop, its switch closing can
    // only be the next tray arriving (the gap may have passed while the power was off).
    const bool indexed = (tray_change_ == TrayChange::next || (resumed_change_ && tray_change_ != TrayChange::leaving)) &&
                         tray_indexed_.get() && tray_present_.get();
    const Duration travel = now - next_tray_at_;
    if (indexed && !resumed_change_ && travel < hal::from_seconds(recipe_.tray_index_min_s)) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "I_TRAY_INDEXED closed %.3f s after I_TRAY_PRESENT saw the next tray, sooner than its "
                    "travel to the stop allows (%.3f s): the indexed switch sticks",
                    hal::to_seconds(travel), recipe_.tray_index_min_s);
      raise("TRAY_INDEX_EARLY", text);
    } else if (indexed) {
      tray_advance_.set(false);
      changing_tray_ = resumed_change_ = false;
      ++counters_.tray_changes;
      log_info("tray changed at " + std::to_string(hal::to_seconds(now)) + " s");
    }
  }
  // Started, the drives hold the axes while a move a previous program began runs out (an
  // unpowered vertical axis falls).
  if (running_ && chain_.is_active(idle_step_)) drives_enable_.set(true);
  chain_.update(now, period, alarms_);
  if (recovering_ && chain_.is_active(ready_step_)) give_up_row_in_flight();
  // After the chain, as its supervisions: what they raise stops the machine next scan.
  monitor();
  if (chain_.is_active(ready_step_) && finished_) running_ = false;
  record_step_time(now);
  lamp_run_.set(running_);
  lamp_fault_.set(false);
}

void FeederProgram::on_fault(Duration) { running_ = false; }

}  // namespace rowfeed::sequences
