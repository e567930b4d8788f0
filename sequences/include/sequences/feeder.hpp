#pragma once
/// \file The feeder program: TIAN et al. 2023's whole-row process as a step chain on the runtime.
///
///   IDLE -start-> homing (HOME_ROD … HOMED) -> READY -running-> CHECK_TRAY -> TO_ROW ->
///   LOWER (tips reach clamp start) -> GRIP (rod extends to the insertion depth) -> HOLD ->
///   RISE -> RETURN (to A, claws spread on the way) -> LOWER_DROP -> RELEASE (rod retracts,
///   plugs drop) -> DROP_DWELL -> GATHER (claws gather, arm rises) -> ROW_DONE ->
///   WAIT_CYCLE | READY
/// After a tray's last row the tray changer starts as the arm leaves the tray (RETURN) and
/// runs beside the sequence; CHECK_TRAY waits for the next tray at the stop.
///
/// Modes: automatic, single cycle (one row, then READY), step (each transition waits for the
/// operator's next()), manual (jog only, from IDLE or READY). Stop finishes the row. E-stop
/// (I_ESTOP_OK false) puts every output in its safe state in the same scan. Any alarm stops
/// the machine in its safe state; after fault reset it must be homed again (start).
#include <array>
#include <map>
#include <string>
#include <vector>

#include "firmware/alarms.hpp"
#include "firmware/iec.hpp"
#include "firmware/io_binding.hpp"
#include "firmware/process_image.hpp"
#include "firmware/retain.hpp"
#include "firmware/step_chain.hpp"
#include "firmware/task.hpp"
#include "sequences/homing.hpp"
#include "sequences/recipe.hpp"

namespace rowfeed::sequences {

enum class Mode { automatic, single_cycle, step, manual };
const char* to_string(Mode m);

/// Production counters, as the PLC keeps them (it cannot see a seedling: the plant scores).
struct FeederCounters {
  int rows = 0;         ///< rows picked and dropped (the cycle counter)
  int trays = 0;        ///< trays finished
  int late_cycles = 0;  ///< rows that started after their cycle timer had run out
  int tray_changes = 0;
  int interrupted_rows = 0;  ///< rows in flight at a restart, given up (see warm_restart)
};

/// A row's end as the production log records it: dropped, or given up after a restart.
struct RowEvent {
  enum class Kind { done, interrupted };
  Kind kind = Kind::done;
  int tray = 0;  ///< trays finished before this one (0 for the first tray of the run)
  int row = 0;
  Duration at{};
};

/// One row's timing. Step times in seconds, keyed by step name.
struct CycleRecord {
  int tray = 0;
  int row = 0;
  Duration start{};
  Duration end{};
  Duration late{};  ///< how far after its slot the row started
  /// Seconds per step; WAIT_CYCLE and CHECK_TRAY count the wait before this row started.
  std::map<std::string, double> step_s;
};

class FeederProgram : public firmware::Program {
 public:
  /// trays_to_run: stop (finished) after this many trays; 0 = run on.
  FeederProgram(Recipe recipe, firmware::ProcessImage& image, firmware::IoBinding& io,
                firmware::AlarmList& alarms, int trays_to_run = 0);

  void update(Duration now, Duration period) override;
  void on_fault(Duration now) override;

  // Operator commands; they take effect at the next scan, as HMI bits do.
  void start() { start_request_ = true; }
  void stop() { stop_request_ = true; }
  void fault_reset() { reset_request_ = true; }
  void set_mode(Mode m);
  Mode mode() const { return mode_; }
  /// Manual jog by `distance_mm` on an axis. Refused (returns the reason) outside manual mode,
  /// while a cycle runs, or under an alarm; empty string when accepted.
  std::string jog(const std::string& axis, double distance_mm);

  bool homed() const { return homing_.homed(); }
  bool running() const { return running_; }
  /// All requested trays done and the arm back at A.
  bool finished() const { return finished_; }
  /// The tray changer is running (beside the sequence's steps).
  bool changing_tray() const { return changing_tray_; }
  const FeederCounters& counters() const { return counters_; }
  const std::vector<CycleRecord>& cycles() const { return cycles_; }
  const Recipe& recipe() const { return recipe_; }
  /// Every row's end, in order, since this program started (not retained: the log keeps them).
  const std::vector<RowEvent>& row_events() const { return row_events_; }

  /// The program's VAR RETAIN: the recipe in force (its JSON text, set_recipe_source), the
  /// tray and row in progress, whether a row is in flight, the counters, the tray change and
  /// its phase. The composition commits the image when changed() (rig/production.hpp).
  firmware::RetainArea& retained() { return retain_; }
  /// The recipe's JSON text, kept in the retained area (a warm restart runs it, whatever the
  /// recipe file now says).
  void set_recipe_source(std::string json) { recipe_source_ = std::move(json); }
  /// Warm restart from a retained image (RetainArea::restore; throws firmware::RetainError).
  /// Started, the program homes first. A row in flight at the power loss is not picked again:
  /// once homed (the needles retracted, the arm raised) it is recorded as interrupted
  /// (RowEvent) and the program goes on with the next row. An interrupted tray change is
  /// taken up from its retained phase; its travel check is skipped (the time it began is gone).
  void warm_restart(const std::string& image);
  firmware::StepChain& chain() { return chain_; }
  const firmware::StepChain& chain() const { return chain_; }
  int current_row() const { return row_; }

 private:
  void build();
  void monitor();
  void record_step_time(Duration now);
  void raise(const std::string& name, const std::string& text);
  /// The row ended (done or given up): the next row, or the next tray.
  void advance_row();
  void start_tray_change();
  void give_up_row_in_flight();
  /// Sensor disagreement: raise `alarm` when `axis` is done but its switch disagrees.
  void supervise(firmware::TON& timer, hal::PulseAxis& axis, bool switch_disagrees, const char* alarm,
                 const char* text);

  Recipe recipe_;
  firmware::ProcessImage& image_;
  firmware::IoBinding& io_;
  firmware::AlarmList& alarms_;
  int trays_to_run_;
  hal::PulseAxis& horizontal_;
  hal::PulseAxis& vertical_;
  hal::PulseAxis& spread_;
  HomingSteps homing_;
  firmware::StepChain chain_;

  firmware::BitRef rod_extend_, rod_retract_, drives_enable_, tray_advance_, lamp_run_, lamp_fault_;
  firmware::BitRef h_home_, v_home_, rod_retracted_, rod_extended_, gathered_, spread_open_, tray_present_,
      tray_indexed_, start_button_, stop_button_, estop_ok_, reset_button_, h_end_, v_low_;
  firmware::RealRef rod_mm_;
  firmware::R_TRIG start_edge_, stop_edge_, reset_edge_;
  // Sensor disagreement: an axis reports done at a switch position but the switch is open.
  firmware::TON h_disagree_, v_disagree_, spread_disagree_;
  // Always on: the rod's end switches against its potentiometer; READY waiting while running.
  firmware::TON rod_retracted_disagree_, rod_extended_disagree_, ready_wait_;
  firmware::R_TRIG h_end_edge_, v_low_edge_;
  bool overtravel_primed_ = false;
  bool h_end_unwatched_ = false, v_low_unwatched_ = false;  // found closed at start, until homed
  /// A home switch must let go and close where the axis's pulses say (AxisHoming::release_mm):
  /// the commanded position of the last scans is kept to look up the count at the moment
  /// the contact moved (IoBinding::input_edge_time), a bounce and a filter before the
  /// program sees it.
  struct CamWatch {
    hal::PulseAxis* axis;
    firmware::BitRef home;
    std::string symbol, alarm;
    double direction;     // of the approach to the switch (AxisHoming::direction)
    double reference_mm;  // away from the switch, where it closes
    double release_mm;    // away from the switch, where it lets go
    double tolerance_mm, tolerance_close_mm;  // in operation
    std::array<std::pair<Duration, double>, 512> history{};  // (scan, mm away): 51 ms at 0.1 ms scans
    std::size_t scans = 0;
    bool was_closed = false;
  };
  std::vector<CamWatch> cams_;
  void watch_cam(CamWatch& c);
  // The tray change, as far as the sensors have shown it: the old tray leaves the stop
  // (indexed opens), the gap between trays passes the present sensor, the next tray covers
  // it (at next_tray_at_), then reaches the stop no sooner than its travel allows.
  // (an int, to be retained)
  struct TrayChange {
    static constexpr int leaving = 0, left = 1, gap = 2, next = 3;
  };
  int tray_change_ = TrayChange::leaving;
  Duration next_tray_at_{};
  bool resumed_change_ = false;  // taken up after a warm restart: no travel check

  AxisMotion h_motion_, v_motion_, s_motion_;
  Mode mode_ = Mode::automatic;
  Duration now_{};
  Duration issued_{};  // when the last axis command went out
  bool start_request_ = false, stop_request_ = false, reset_request_ = false;
  bool running_ = false, stopping_ = false, finished_ = false, in_fault_ = false;
  bool changing_tray_ = false;  // the tray changer runs (beside the sequence)
  int row_ = 0;
  int idle_step_ = 0, ready_step_ = 0, wait_step_ = 0;
  Duration slot_{};  // when the present row was due to start
  bool have_slot_ = false;
  FeederCounters counters_;
  bool row_in_flight_ = false;  // between TO_ROW and ROW_DONE (retained)
  bool recovering_ = false;     // warm restart with a row in flight: give it up once homed
  std::string recipe_source_;
  firmware::RetainArea retain_;
  std::vector<RowEvent> row_events_;
  std::vector<CycleRecord> cycles_;
  CycleRecord current_;
  std::map<std::string, double> between_rows_;  // WAIT_CYCLE / CHECK_TRAY time before the next row
  int last_step_ = -1;
  Duration step_entered_{};
};

}  // namespace rowfeed::sequences
