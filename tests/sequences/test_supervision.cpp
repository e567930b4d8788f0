// Scenario tests: the plausibility checks the fault campaign asked for (rowfeed faults), and the
// seedlings' accounting through a row and an E-stop, on the simulated clock.
#include <catch2/catch.hpp>

#include "line.hpp"

using rowfeed::test::Line;
using namespace rowfeed;

namespace {
// The name of the first alarm the run raises, "" when it finishes without one.
std::string first_alarm(Line& l, double max_s = 60.0) {
  l.program.start();
  l.run_until([&] { return l.rig.alarms().any_active() || l.program.finished(); }, max_s);
  const auto a = l.rig.alarms().first_active();
  return a ? a->name : "";
}
}  // namespace

TEST_CASE("the push rod's end switches are checked against its potentiometer", "[feeder][plausibility]") {
  SECTION("I_ROD_EXTENDED stuck closed: the grip would end at once, with no plug held") {
    Line l(1, {"rod_extended:stuck_on@6.0"});
    CHECK(first_alarm(l) == "ROD_SENSOR_DISAGREE");
    CHECK(l.rig.alarms().first_active()->text.find("I_ROD_EXTENDED is closed but AI_ROD_MM reads") == 0);
  }
  SECTION("I_ROD_RETRACTED stuck closed: the drop would not wait for the needles to open") {
    Line l(1, {"rod_retracted:stuck_on@5.5"});
    CHECK(first_alarm(l) == "ROD_SENSOR_DISAGREE");
  }
  SECTION("the potentiometer's wire broken: it reads 0 while the rod runs to its end switch") {
    Line l(1, {"rod_pot:broken_wire@5.5"});
    CHECK(first_alarm(l) == "ROD_SENSOR_DISAGREE");
  }
}

TEST_CASE("a vertical drive jammed at the top is found before the grip", "[feeder][lost_steps]") {
  // Homed by 6.06 s, the arm waits raised: lowered by its pulses, I_V_HOME must let go.
  Line l(1, {"vertical:jammed@6.1"});
  CHECK(first_alarm(l) == "V_LOST_STEPS");
  l.task.scan();  // the scan after the alarm stops the machine
  CHECK(l.program.chain().active_name() == "IDLE");  // stopped, to be homed again after a reset
  CHECK(l.handling().places().on_needles == 0);
  CHECK(l.program.counters().rows == 0);
}

TEST_CASE("an overtravel limit closing stops the machine", "[feeder][overtravel]") {
  Line h(1, {"h_end:stuck_on@3.0"});
  CHECK(first_alarm(h) == "H_OVERTRAVEL");
  Line v(1, {"v_low:stuck_on@7.0"});
  CHECK(first_alarm(v) == "V_OVERTRAVEL");
}

TEST_CASE("running, READY does not wait for ever for an arm that never reads raised", "[feeder][plausibility]") {
  // I_V_HOME's wire breaks while the arm is up after homing: READY would wait for it.
  Line l(1, {"v_home:broken_wire@6.06"});
  const std::string alarm = first_alarm(l, 30.0);
  CHECK((alarm == "NOT_AT_HOME" || alarm == "V_LOST_STEPS"));
  CHECK(l.t() < 6.06 + 3.0 + 0.5);  // within the move supervision (3 s)
}

TEST_CASE("every seedling is in one place through a row, and an E-stop leaves them where they are",
          "[feeder][accounting]") {
  Line l(1);
  l.program.start();
  REQUIRE(l.run_to_step("RETURN", 20.0));
  const plant::SeedlingPlaces carrying = l.handling().places();
  const plant::Score picked = l.handling().score();
  // The first row's seedlings that came out whole are on the needles; the others failed.
  // score() counts the decided cells whose fate is known; those on the needles are not yet.
  CHECK(carrying.failed == picked.not_picked + picked.broken);
  CHECK(carrying.in_cells + carrying.on_needles + carrying.failed == carrying.drawn);
  CHECK(carrying.on_needles > 0);
  CHECK(carrying.in_cups == 0);
  CHECK(carrying.drawn == carrying.in_cells + carrying.on_needles + carrying.in_cups + carrying.failed);
  // An E-stop on the way to the cups: the plugs stay on the needles, counted once.
  l.door.hold_input("I_ESTOP_OK", false);
  REQUIRE(l.run_until([&] { return l.rig.io().in_safe_state(); }, 1.0));
  l.run_until([] { return false; }, 0.5);
  const plant::SeedlingPlaces stopped = l.handling().places();
  CHECK(stopped.on_needles == carrying.on_needles);
  CHECK(stopped.drawn == stopped.in_cells + stopped.on_needles + stopped.in_cups + stopped.failed);
  // A fault-free row: at its end the needles are empty and the cups hold the successes.
  Line f(1);
  f.program.start();
  REQUIRE(f.run_until([&] { return f.program.counters().rows == 1; }, 20.0));
  const plant::SeedlingPlaces row = f.handling().places();
  CHECK(row.on_needles == 0);
  CHECK(row.in_cups == f.handling().score().success);
  CHECK(row.failed == f.handling().score().not_picked + f.handling().score().broken + f.handling().score().missed_cup);
  CHECK(row.in_cups + row.failed == f.handling().score().seedlings);
}

TEST_CASE("a drive that follows 30 % of its pulses is found where its home switch lets go or closes",
          "[feeder][lost_steps]") {
  // Homing ends with a slow move off each home switch (AxisHoming::release_mm): with the fault
  // from power-up, the carriage covers 30 % of the pulses' 1.4 mm past the switch point, and
  // I_H_HOME (which lets go 0.5 mm past it, 0.97 with the belt's load) is still closed.
  SECTION("from power-up: the homing's cam check") {
    Line l(1, {"horizontal:slow@0"});
    CHECK(first_alarm(l) == "HORIZONTAL_HOME_CAM");
    CHECK(l.program.counters().rows == 0);
    CHECK(l.rig.alarms().first_active()->text.find("I_H_HOME still closed at") == 0);  // homing
  }
  // From rest at 0 (1.0 mm inside the switch) it lets go at 1.5 / 0.3 = 5 mm, past 1.5 + 2.0.
  SECTION("from rest at the top, after homing: the first lowering") {
    {
      Line ref;
      ref.program.start();
      REQUIRE(ref.run_until([&] { return ref.t() >= 6.2; }, 10.0));
      REQUIRE(ref.program.chain().active_name() == "TO_ROW");  // the vertical waits at the top
    }
    Line l(1, {"vertical:slow@6.2"});
    CHECK(first_alarm(l) == "V_LOST_STEPS");
    CHECK(l.rig.alarms().first_active()->text.find("I_V_HOME let go at") == 0);
    CHECK(l.program.counters().rows == 0);
  }
  // Starting as the carriage passes the switch's release point while parking, the count still
  // lets go about where it should; the switch closes on a return only as the pulses near 0,
  // short of the 1.0 mm where it closes (by the second row: the first closes at 0.4 mm).
  SECTION("from the switch's release point: the return") {
    Line l(1, {"horizontal:slow@4.468"});  // mid HORIZONTAL_PARK (4.426-4.510 s; 4.466 before the
                                           // pulse edges were timed within the sub-step: 2 ms later)
    CHECK(first_alarm(l) == "H_LOST_STEPS");
    CHECK(l.rig.alarms().first_active()->text.find("I_H_HOME closed at") == 0);
    CHECK(l.program.counters().rows <= 1);
  }
}

TEST_CASE("fault-free at 16 to 26 picks a minute, the home switches' cam checks stay quiet", "[feeder][lost_steps]") {
  for (double rate : {16.0, 20.0, 24.0, 26.0}) {
    INFO(rate << " /min");
    Line l(1, {}, rate, 1);
    CHECK(first_alarm(l, 120.0) == "");
    CHECK(l.program.finished());
    CHECK(l.program.counters().rows == 12);
  }
}

TEST_CASE("the tray change is checked against the tray's travel", "[feeder][tray]") {
  // The present sensor sits at mid tray: the next tray covers it 270 mm before the stop, 0.675 s
  // at 400 mm/s, and I_TRAY_INDEXED may close no sooner than 0.3 s after (Recipe::tray_index_min_s).
  Line l(2, {}, 24.0, 2);
  l.program.start();
  REQUIRE(l.run_until([&] { return l.program.changing_tray(); }, 60.0));
  const double started = l.t();
  SECTION("fault-free: the change ends once the next tray is at its stop") {
    REQUIRE(l.run_until([&] { return !l.program.changing_tray(); }, 10.0));
    CHECK(l.t() - started == Approx(600.0 / 400.0).margin(0.05));  // tray length + gap at 400 mm/s
    CHECK_FALSE(l.rig.alarms().any_active());
  }
  SECTION("I_TRAY_INDEXED sticks closed as the gap between trays passes the present sensor") {
    REQUIRE(l.run_until([&] { return l.t() >= started + 0.75; }, 1.0));
    l.door.inject("tray_indexed:stuck_on");
    REQUIRE(l.run_until([&] { return l.rig.alarms().any_active(); }, 5.0));
    CHECK(l.rig.alarms().first_active()->name == "TRAY_INDEX_EARLY");
    CHECK(l.t() - started < 1.0);
  }
  SECTION("I_TRAY_PRESENT sticks closed: no gap is seen, the change never ends") {
    l.door.inject("tray_present:stuck_on");
    REQUIRE(l.run_until([&] { return l.rig.alarms().any_active(); }, 20.0));
    CHECK(l.rig.alarms().first_active()->name == "TRAY_MISSING");
  }
}
