#include "sequences/homing.hpp"

#include <cstdio>

#include "sequences/actions.hpp"

namespace rowfeed::sequences {

using firmware::StepChain;
using firmware::Term;

HomingPlan HomingPlan::feeder_default() {
  HomingPlan p;
  // The home switches let go 0.5 mm past their closing point (their hysteresis: machine.json),
  // so at reference 1.0 + 0.5 mm. Measured at 5 mm/s: the vertical at 1.6 mm, the
  // horizontal at 1.97 mm (it trails its pulses against the belt's 20 N load), hence its
  // larger allowance. A drive following 30 % of its pulses lets go at about 1.0 + 1.0 / 0.3 = 4.3 mm
  // in the homing check, and at about 5 mm when it starts from rest at 0.
  p.axes = {
      {"vertical", "I_V_HOME", -1.0, 100.0, 5.0, 2000.0, 8.0, 1.0, 1.5, 0.5, 2.5, 0.6, std::chrono::seconds(8)},
      {"horizontal", "I_H_HOME", -1.0, 200.0, 5.0, 2000.0, 8.0, 1.0, 1.5, 0.9, 2.5, 0.6, std::chrono::seconds(10)},
      // The claws run between two switches, so their own travel shows a loss.
      {"spread", "I_SPREAD_GATHERED", -1.0, 150.0, 5.0, 2000.0, 8.0, 1.0, 0.0, 0.9, 2.5, 0.6, std::chrono::seconds(10)},
  };
  return p;
}

HomingSteps::HomingSteps(HomingPlan plan, firmware::ProcessImage& image, firmware::IoBinding& io,
                         firmware::AlarmList& alarms)
    : plan_(std::move(plan)), image_(image), io_(io), alarms_(alarms) {
  records_.push_back({"rod", {}, {}, false});
  for (const auto& a : plan_.axes) records_.push_back({a.axis, {}, {}, false});
}

HomingSteps::Built HomingSteps::build(StepChain& chain) {
  auto enable = image_.bit(plan_.drives_enable_output);
  auto retract = image_.bit(plan_.rod_retract_output);
  auto retracted = image_.bit(plan_.rod_retracted_input);

  const int rod =
      chain.add_step("HOME_ROD",
                     act(
                         [this, enable, retract]() mutable {
                           homed_ = false;
                           enable.set(true);
                           retract.set(true);
                           records_[0].started = now_;
                         },
                         {},
                         [this, retract]() mutable {
                           retract.set(false);
                           records_[0].finished = now_;
                           records_[0].done = true;
                         }),
                     plan_.rod_supervision, "ROD_HOME_TIMEOUT",
                     "push rod did not reach its retracted end switch " + plan_.rod_retracted_input);
  int previous = rod;
  std::vector<Term> previous_exit = {{plan_.rod_retracted_input, [retracted] { return retracted.get(); }}};

  for (std::size_t i = 0; i < plan_.axes.size(); ++i) {
    const AxisHoming& a = plan_.axes[i];
    hal::PulseAxis& axis = io_.axis(a.axis);
    auto sw = image_.bit(a.home_switch);
    std::string up = a.axis;
    for (char& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    const std::string alarm = up + "_HOME_TIMEOUT";
    const std::string text = a.axis + " axis did not reference on " + a.home_switch;
    HomingRecord& rec = records_[i + 1];
    auto stopped = [&axis] { return !axis.status().busy; };

    const int fast = chain.add_step(up + "_FAST", act([this, &axis, a, &rec] {
                                      rec.started = now_;
                                      axis.move_velocity(a.direction * a.fast_mm_s, a.accel_mm_s2);
                                    }),
                                    a.supervision, alarm, text + " (fast approach)");
    const int brake = chain.add_step(up + "_BRAKE", act([&axis, a] { axis.stop(a.accel_mm_s2); }),
                                     a.supervision, alarm, text + " (stopping)");
    const int backoff = chain.add_step(
        up + "_BACKOFF",
        act([&axis, a] { axis.move_relative(-a.direction * a.backoff_mm, a.fast_mm_s / 2, a.accel_mm_s2); }),
        a.supervision, alarm, text + " (switch did not open on backing off)");
    const int slow = chain.add_step(
        up + "_SLOW", act([&axis, a] { axis.move_velocity(a.direction * a.slow_mm_s, a.accel_mm_s2); }),
        a.supervision, alarm, text + " (slow approach)");
    const bool cam_check = a.release_mm > 0.0;
    auto finish = [this, &rec] {
      rec.finished = now_;
      rec.done = true;
    };
    const int set = chain.add_step(up + "_SET",
                                   act([&axis, a] { axis.stop(a.accel_mm_s2); }, {},
                                       [&axis, a, cam_check, finish] {
                                         axis.set_position(a.direction < 0 ? a.reference_mm : -a.reference_mm);
                                         if (!cam_check) finish();
                                       }),
                                   a.supervision, alarm, text + " (final stop)");

    chain.add_transition(previous, fast, previous_exit);
    chain.add_transition(fast, brake, {{a.home_switch, [sw] { return sw.get(); }}});
    chain.add_transition(brake, backoff, {{a.axis + " stopped", stopped}});
    chain.add_transition(
        backoff, slow,
        {{a.axis + " stopped", stopped}, {"not " + a.home_switch, [sw] { return !sw.get(); }}});
    chain.add_transition(slow, set, {{a.home_switch, [sw] { return sw.get(); }}});
    if (!cam_check) {
      previous = set;
      previous_exit = {{a.axis + " stopped", stopped}};
      continue;
    }
    // Off the switch at the slow speed: it must let go where its hysteresis says.
    const double limit_mm = a.release_mm + a.release_tolerance_mm;
    const int cam = chain.add_step(
        up + "_CAM",
        act(
            [this, &axis, a, limit_mm] {
              cam_issued_ = now_;
              axis.move_absolute(-a.direction * (limit_mm + 1.0), a.slow_mm_s, a.accel_mm_s2);
            },
            [this, &axis, sw, a, limit_mm, up] {
              // The status is fresh from the scan after the command (and the set_position
              // before it): until then it may still count from the old zero.
              if (now_ <= cam_issued_) return;
              const double away_mm = -a.direction * axis.status().commanded_position_mm;
              if (!sw.get() || away_mm <= limit_mm) return;
              char msg[200];
              std::snprintf(msg, sizeof msg,
                            "%s still closed at %.2f mm by the pulses, past where it lets go (%.2f + %.2f mm): the "
                            "drive does not follow its pulses",
                            a.home_switch.c_str(), away_mm, a.release_mm, a.release_tolerance_mm);
              alarms_.raise(up + "_HOME_CAM", msg, now_);
            }),
        a.supervision, alarm, text + " (off the switch)");
    const int park = chain.add_step(
        up + "_PARK", act([&axis, a] { axis.move_absolute(0.0, a.fast_mm_s / 2, a.accel_mm_s2); }, {}, finish),
        a.supervision, alarm, text + " (back to 0)");
    chain.add_transition(set, cam, {{a.axis + " stopped", stopped}});
    chain.add_transition(cam, park, {{a.axis + " stopped", stopped}, {"not " + a.home_switch, [sw] { return !sw.get(); }}});
    previous = park;
    previous_exit = {{a.axis + " stopped", stopped}, {a.home_switch, [sw] { return sw.get(); }}};
  }

  const int homed = chain.add_step("HOMED", act([this] { homed_ = true; }));
  chain.add_transition(previous, homed, previous_exit);
  return {rod, homed};
}

HomingProgram::HomingProgram(HomingPlan plan, firmware::ProcessImage& image, firmware::IoBinding& io,
                             firmware::AlarmList& alarms)
    : io_(io), alarms_(alarms), steps_(std::move(plan), image, io, alarms), chain_("homing") {
  chain_.set_initial(steps_.build(chain_).first);
}

void HomingProgram::update(Duration now, Duration period) {
  steps_.set_now(now);
  // An alarm stops the chain where it is; the task's safe state takes the outputs.
  if (alarms_.any_active()) {
    io_.enter_safe_state();
    return;
  }
  chain_.update(now, period, alarms_);
}

void HomingProgram::on_fault(Duration) {}

}  // namespace rowfeed::sequences
