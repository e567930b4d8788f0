#pragma once
/// \file Reference-point homing as a step chain: each axis approaches its home switch fast,
/// backs off until the switch opens, approaches again slowly and takes the switch point as
/// zero; the push rod retracts to its internal end switch. Used alone (`--program homing`)
/// and as the reset phase of the feeder program.
#include <string>
#include <vector>

#include "firmware/alarms.hpp"
#include "firmware/io_binding.hpp"
#include "firmware/process_image.hpp"
#include "firmware/step_chain.hpp"
#include "firmware/task.hpp"

namespace rowfeed::sequences {

using hal::Duration;

/// One axis to reference on a switch.
struct AxisHoming {
  std::string axis;          ///< HAL axis name ("vertical")
  std::string home_switch;   ///< input symbol that closes at the reference point
  double direction = -1.0;   ///< sign of the approach (toward the switch)
  double fast_mm_s = 100.0;  ///< first approach
  double slow_mm_s = 5.0;    ///< final approach: overshoot v^2/2a = 6 um at 2000 mm/s^2
  double accel_mm_s2 = 2000.0;
  double backoff_mm = 8.0;  ///< leaves the switch's hysteresis band
  /// Coordinate given to the switch point. Zero then lies this far inside the switch's band,
  /// so "at home" does not balance on the contact's edge.
  double reference_mm = 1.0;
  /// Away from the switch, the coordinate where it lets go: reference_mm plus the switch's
  /// hysteresis. 0 = not watched. An open-loop drive that follows only part of its pulses
  /// comes back to the switch on its count, so where the switch lets go is where the loss
  /// shows. Homing checks it in a slow move off the switch (<AXIS>_CAM), then parks at 0.
  double release_mm = 0.0;
  /// In the slow homing check (5 mm/s: a 20 ms scan and the filter add 0.15 mm). The feeder's
  /// horizontal takes 0.9: against the belt's 20 N load it trails its pulses by ~0.5 mm.
  double release_tolerance_mm = 0.5;
  /// In operation, each edge is placed at the contact's first move (IoBinding::input_edge_time),
  /// so what is left is the carriage trailing its pulses at full acceleration (rotor lag, belt
  /// stretch): fault-free from 8 to 40/min it let go at 1.6-3.3 mm and closed at 0.7-1.5 mm.
  double release_tolerance_run_mm = 2.5;
  double close_tolerance_run_mm = 0.6;
  Duration supervision = std::chrono::seconds(10);  ///< per step; beyond it the step alarms
};

struct HomingPlan {
  std::string rod_retract_output = "Q_ROD_RETRACT";
  std::string rod_retracted_input = "I_ROD_RETRACTED";
  std::string drives_enable_output = "Q_DRIVES_ENABLE";
  Duration rod_supervision = std::chrono::seconds(3);
  std::vector<AxisHoming> axes;  ///< homed in this order, after the push rod

  /// The feeder's order: push rod, vertical (lift first, never drag needles), horizontal, spread.
  static HomingPlan feeder_default();
};

/// Time each part took, in simulated time, filled as the chain runs.
struct HomingRecord {
  std::string name;  ///< "rod" or the axis name
  Duration started{};
  Duration finished{};
  bool done = false;
};

/// Adds the homing steps to `chain`; the caller links into `first` and out of `last`
/// ("HOMED").
class HomingSteps {
 public:
  /// `alarms` takes the cam check's alarm (<AXIS>_HOME_CAM).
  HomingSteps(HomingPlan plan, firmware::ProcessImage& image, firmware::IoBinding& io,
              firmware::AlarmList& alarms);
  struct Built {
    int first;
    int last;
  };
  Built build(firmware::StepChain& chain);
  const std::vector<HomingRecord>& records() const { return records_; }
  const HomingPlan& plan() const { return plan_; }
  bool homed() const { return homed_; }
  void clear() {
    homed_ = false;
    for (auto& r : records_) r = HomingRecord{r.name, {}, {}, false};
  }
  void set_now(Duration now) { now_ = now; }

 private:
  HomingPlan plan_;
  firmware::ProcessImage& image_;
  firmware::IoBinding& io_;
  firmware::AlarmList& alarms_;
  std::vector<HomingRecord> records_;
  Duration now_{};
  Duration cam_issued_{};  // when the axis homing now was sent off its switch (its status is fresh after)
  bool homed_ = false;
};

/// The demo program: home everything once, then stay in HOMED.
class HomingProgram : public firmware::Program {
 public:
  HomingProgram(HomingPlan plan, firmware::ProcessImage& image, firmware::IoBinding& io,
                firmware::AlarmList& alarms);
  void update(Duration now, Duration period) override;
  void on_fault(Duration now) override;
  bool homed() const { return steps_.homed(); }
  const std::vector<HomingRecord>& records() const { return steps_.records(); }
  firmware::StepChain& chain() { return chain_; }

 private:
  firmware::IoBinding& io_;
  firmware::AlarmList& alarms_;
  HomingSteps steps_;
  firmware::StepChain chain_;
};

}  // namespace rowfeed::sequences
