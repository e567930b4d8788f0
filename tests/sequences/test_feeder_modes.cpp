// Scenario tests: the feeder program through its modes and alarms, against the simulated
// machine on the simulated clock.
#include <catch2/catch.hpp>

#include <fstream>

#include "common/config_error.hpp"
#include "line.hpp"

using rowfeed::test::Line;
using namespace rowfeed;

namespace {

// Every output as delivered to the plant equals its safe value from the symbol table.
void require_outputs_safe(Line& l) {
  for (const hal::Symbol* s : l.rig.config().symbols.in_area(hal::Area::output)) {
    INFO("output " << s->name);
    CHECK(l.door.output(s->name) == (s->safe_value != 0.0));
  }
}

}  // namespace

TEST_CASE("a full row: home, pick, spread, drop, gather, back at A", "[feeder][scenario]") {
  Line l;
  l.program.start();
  REQUIRE(l.run_until([&] { return l.program.counters().rows == 1; }, 30.0));
  // Homing takes a few seconds; a row at 24/min must fit in its 2.5 s slot.
  const auto& c = l.program.cycles().front();
  CHECK(hal::to_seconds(c.end - c.start) < 2.5);
  CHECK(l.handling().rows_decided() == 1);
  const auto s = l.handling().score();
  CHECK(s.cells == 6);  // one row of six cells decided
  CHECK(s.seedlings <= 6);
  CHECK(s.success + s.not_picked + s.broken + s.missed_cup == s.seedlings);
  REQUIRE(l.run_until([&] { return l.program.chain().active_name() == "WAIT_CYCLE"; }, 1.0));
  // Back at A, raised, claws gathered: the switches say so, not just the pulses.
  CHECK(l.door.input("I_H_HOME"));
  CHECK(l.door.input("I_V_HOME"));
  CHECK(l.door.input("I_ROD_RETRACTED"));
  CHECK(l.door.state().horizontal.lost_steps == 0);
}

TEST_CASE("E-stop in every step puts all outputs in their safe state within one scan", "[feeder][estop]") {
  const std::vector<std::string> steps = {
      "HOME_ROD", "VERTICAL_FAST", "HORIZONTAL_SLOW", "SPREAD_BACKOFF", "READY", "TO_ROW",
      "LOWER",    "GRIP",          "HOLD",            "RISE",           "RETURN", "LOWER_DROP",
      "RELEASE",  "DROP_DWELL",    "GATHER",          "WAIT_CYCLE"};
  for (const auto& step : steps) {
    DYNAMIC_SECTION("E-stop in " << step) {
      Line l;
      l.program.start();
      REQUIRE(l.run_to_step(step));
      l.task.scan();  // the step's entry actions run in the scan after its transition
      // Something is energised in most steps (drives at least): the E-stop must drop it.
      REQUIRE(l.door.output("Q_DRIVES_ENABLE"));
      l.door.set_panel("estop_ok", false);
      l.task.scan();
      require_outputs_safe(l);
      CHECK(l.rig.alarms().is_active("ESTOP"));
      CHECK(l.door.panel().lamp_fault);
      // The axes ramp down and stay down.
      l.run_until([] { return false; }, 0.5);
      for (const char* ax : {"horizontal", "vertical", "spread"}) {
        INFO(ax);
        CHECK_FALSE(l.rig.io().axis(ax).status().busy);
      }
      require_outputs_safe(l);
    }
  }
}

TEST_CASE("after an E-stop: reset is refused while the loop is open, then the machine re-homes and runs", "[feeder][estop]") {
  Line l;
  l.program.start();
  REQUIRE(l.run_to_step("RETURN"));
  l.door.set_panel("estop_ok", false);
  l.task.scan();
  l.program.fault_reset();
  l.task.scan();
  CHECK(l.rig.alarms().is_active("ESTOP"));  // condition still there
  l.door.set_panel("estop_ok", true);
  l.task.scan();
  l.program.fault_reset();
  l.task.scan();
  CHECK_FALSE(l.rig.alarms().any_active());
  CHECK(l.program.chain().active_name() == "IDLE");
  CHECK_FALSE(l.program.homed());
  const int rows = l.program.counters().rows;
  l.program.start();
  REQUIRE(l.run_until([&] { return l.program.counters().rows == rows + 1; }, 30.0));
  CHECK(l.program.homed());
}

TEST_CASE("a stalled horizontal stepper is found by its home switch", "[feeder][lost_steps]") {
  // The PLC keeps pulsing a jammed drive and believes the pulses; only the home switch tells.
  SECTION("jammed on the way back: at A by its pulses, the home switch is open") {
    Line l(1, {"horizontal:jammed@7.0"});  // homed by 6.1 s; the first return runs 6.8-7.3 s
    l.program.start();
    REQUIRE(l.run_until([&] { return l.rig.alarms().any_active(); }, 30.0));
    CHECK(l.rig.alarms().first_active()->name == "H_LOST_STEPS");
    CHECK(l.door.state().horizontal.position_mm > 20.0);  // stuck out over the tray side
    CHECK(l.door.state().horizontal.lost_steps != 0);
    l.task.scan();
    require_outputs_safe(l);
  }
  SECTION("jammed at A: at the row by its pulses, the home switch is still closed") {
    Line l(1, {"horizontal:jammed@7.6"});  // the arm is back at A, dropping
    l.program.start();
    REQUIRE(l.run_until([&] { return l.rig.alarms().any_active(); }, 30.0));
    CHECK(l.rig.alarms().first_active()->name == "H_LOST_STEPS");
    CHECK(l.door.state().horizontal.position_mm < 1.0);
    CHECK(l.program.counters().rows == 1);  // found at the next row's travel
  }
}

TEST_CASE("a missing tray stops the machine before the pick", "[feeder][tray]") {
  Line l(0);  // no tray in the machine
  l.program.start();
  double lowest_tip_mm = 1e9;
  REQUIRE(l.run_until(
      [&] {
        lowest_tip_mm = std::min(lowest_tip_mm, l.door.state().claw.tip_z_mm);
        return l.rig.alarms().any_active();
      },
      30.0));
  CHECK(l.rig.alarms().first_active()->name == "TRAY_MISSING");
  CHECK(lowest_tip_mm > 40.0);  // the arm never went down toward the tray (raised: 60 mm)
  CHECK(l.program.counters().rows == 0);
}

TEST_CASE("stop finishes the row, then the machine waits in READY", "[feeder][stop]") {
  Line l;
  l.program.start();
  REQUIRE(l.run_to_step("GRIP"));
  l.program.stop();
  REQUIRE(l.run_to_step("READY", 5.0));
  CHECK(l.program.counters().rows == 1);
  // The row was finished: its plugs were dropped into the cups, none is still on the claws.
  CHECK(l.handling().rows_decided() == 1);
  CHECK(l.handling().score().success + l.handling().score().missed_cup >= 1);
  CHECK(l.door.input("I_ROD_RETRACTED"));
  l.run_until([] { return false; }, 5.0);
  CHECK(l.program.counters().rows == 1);
  CHECK(l.program.chain().active_name() == "READY");
  CHECK_FALSE(l.door.panel().lamp_run);
}

TEST_CASE("single cycle runs one row", "[feeder][modes]") {
  Line l;
  l.program.set_mode(sequences::Mode::single_cycle);
  l.program.start();
  REQUIRE(l.run_until([&] { return l.program.counters().rows == 1; }, 30.0));
  l.run_until([] { return false; }, 5.0);
  CHECK(l.program.counters().rows == 1);
  CHECK(l.program.chain().active_name() == "READY");
}

TEST_CASE("step mode fires each transition only on next()", "[feeder][modes]") {
  Line l;
  l.program.set_mode(sequences::Mode::step);
  l.program.start();
  l.run_until([] { return false; }, 1.0);
  CHECK(l.program.chain().active_name() == "IDLE");
  CHECK(l.program.chain().transition_ready());
  l.program.chain().next();
  l.task.scan();
  CHECK(l.program.chain().active_name() == "HOME_ROD");
}

TEST_CASE("jog works only in manual mode", "[feeder][modes]") {
  Line l;
  CHECK(l.program.jog("horizontal", 10.0).find("manual") != std::string::npos);
  l.program.set_mode(sequences::Mode::manual);
  CHECK(l.program.jog("sideways", 10.0).find("unknown axis") != std::string::npos);
  const double before = l.rig.io().axis("horizontal").status().commanded_position_mm;
  CHECK(l.program.jog("horizontal", 10.0).empty());
  l.run_until([] { return false; }, 1.0);
  CHECK(l.rig.io().axis("horizontal").status().commanded_position_mm == Approx(before + 10.0).margin(0.1));
  CHECK(l.door.state().horizontal.position_mm == Approx(before + 10.0).margin(0.5));
  // Manual mode does not start the sequence.
  l.program.start();
  l.run_until([] { return false; }, 1.0);
  CHECK(l.program.chain().active_name() == "IDLE");
}

TEST_CASE("recipes are checked field by field", "[feeder][recipe]") {
  // The shipped 72-cell recipe with `patch` merged in (null removes a key).
  auto recipe = [](const char* patch) {
    std::ifstream f(ROWFEED_SOURCE_DIR "/config/recipes/tray72.json");
    nlohmann::json j = nlohmann::json::parse(f);
    j.merge_patch(nlohmann::json::parse(patch));
    return j;
  };
  nlohmann::json j = recipe(R"({"insertion_depth_mm": 90})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"),
                      Catch::Contains("r.json: insertion_depth_mm") && Catch::Contains("expected a number in [5, 60]"));
  j = recipe(R"({"tray_cells": 73})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), Catch::Contains("72, 105 or 128"));
  j = recipe(R"({"rate_per_mim": 20})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), Catch::Contains("rate_per_mim: unknown key 'rate_per_mim' (did you mean 'rate_per_min'?)"));
  // A misspelt key is named before the key it leaves missing.
  j = recipe(R"({"rate_per_min": null, "rate_per_mim": 20})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), Catch::Contains("unknown key 'rate_per_mim'"));
  j = recipe(R"({"insertion_depth_mm": 34, "clamp_start_mm": -18})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), Catch::Contains("50 mm"));
  // '_' keys are notes, at the top and in a motion.
  j = recipe(R"({"_note": "as tray72", "horizontal": {"_why": "TIAN 2023", "speed_mm_s": 900}})");
  CHECK(sequences::Recipe::from_json(j, "r.json").horizontal.speed_mm_s == 900);
  j = recipe(R"({"vertical": {"sped_mm_s": 900}})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"),
                      Catch::Contains("r.json: vertical.sped_mm_s: unknown key 'sped_mm_s' (did you mean 'speed_mm_s'?)"));
  j = recipe(R"({"horizontal": {"speed_mm_s": "fast"}})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"),
                      Catch::Contains("r.json: horizontal.speed_mm_s: expected a number"));
  // Required keys are never defaulted; the optional ones may be left out.
  for (const char* key : {"tray_cells", "claws", "rows", "tray_pitch_mm", "cup_pitch_mm", "row_pitch_mm",
                          "first_row_x_mm", "raised_tip_height_mm", "rate_per_min", "insertion_depth_mm",
                          "clamp_start_mm", "drop_height_mm", "horizontal", "spread_limit"}) {
    j = recipe("{}");
    j.erase(key);
    REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), std::string("r.json: ") + key + ": missing");
  }
  j = recipe(R"({"spread": {"speed_mm_s": null}})");
  REQUIRE_THROWS_WITH(sequences::Recipe::from_json(j, "r.json"), "r.json: spread.speed_mm_s: missing");
  j = recipe(R"({"name": null, "rod_coast_mm": null, "grip_dwell_s": null, "drop_dwell_s": null,
                 "reference_rate_per_min": null, "scale_motion_with_rate": null, "move_supervision_s": null,
                 "rod_supervision_s": null, "tray_change_supervision_s": null})");
  CHECK(sequences::Recipe::from_json(j, "r.json").grip_dwell_s == 0.05);
  // The shipped recipes load, and their geometry agrees with the plant's trays.
  for (int cells : {72, 105, 128}) {
    const auto r = sequences::Recipe::for_tray(ROWFEED_SOURCE_DIR "/config", cells);
    const auto lay = plant::tray_layout(cells);
    CHECK(r.claws == lay.columns);
    CHECK(r.rows == lay.rows);
    CHECK(r.tray_pitch_mm == lay.column_pitch_mm);
    CHECK(r.row_pitch_mm == Approx(lay.row_pitch_mm));
  }
}

TEST_CASE("motion scales with the rate: speed with it, acceleration with its square", "[feeder][recipe]") {
  auto r = rowfeed::test::recipe72(16.0);
  const auto m = r.at_rate(r.horizontal, r.horizontal_limit);
  CHECK(m.speed_mm_s == Approx(r.horizontal.speed_mm_s * 16.0 / 24.0));
  CHECK(m.accel_mm_s2 == Approx(r.horizontal.accel_mm_s2 * (16.0 / 24.0) * (16.0 / 24.0)));
  r.rate_per_min = 60.0;
  const auto capped = r.at_rate(r.horizontal, r.horizontal_limit);
  CHECK(capped.speed_mm_s == r.horizontal_limit.speed_mm_s);
  CHECK(capped.accel_mm_s2 == r.horizontal_limit.accel_mm_s2);
}
