// The rig: one reading of the configuration folder, plug models by name, the backend by
// configuration, the task at the configured scan period.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "rig/rig.hpp"
#include "sequences/homing.hpp"
#include "support/config.hpp"

using namespace rowfeed;
namespace fs = std::filesystem;

namespace {
// config/ copied, with plc.json replaced by `plc` (none when empty).
fs::path config_with_plc(const std::string& plc) {
  const fs::path dir = fs::temp_directory_path() / ("rowfeed_rig_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::copy(ROWFEED_SOURCE_DIR "/config", dir, fs::copy_options::recursive);
  fs::remove(dir / "plc.json");
  if (!plc.empty()) std::ofstream(dir / "plc.json") << plc;
  return dir;
}
}  // namespace

TEST_CASE("plc.json sets the scan period and watchdog of every task the rig makes", "[rig]") {
  CHECK(test::config().task.period == std::chrono::milliseconds(1));
  const auto dir = config_with_plc(R"({"_note": "slower PLC", "scan_period_ms": 2.5, "watchdog_ms": 40})");
  const auto c = rig::ConfigFolder::load(dir.string());
  CHECK(c.task.period == std::chrono::microseconds(2500));
  CHECK(c.task.watchdog == std::chrono::milliseconds(40));
  rig::Rig r(c, rig::WorldChoice{});
  sequences::HomingProgram homing(sequences::HomingPlan::feeder_default(), r.image(), r.io(), r.alarms());
  auto task = r.make_task(homing);
  task.run_scans(4);
  CHECK(task.now() == std::chrono::microseconds(10000));
  // The sim backend advances the plant by the same period: 10 sub-steps of 0.25 ms a scan.
  CHECK(r.sim()->substep() == std::chrono::microseconds(250));
  CHECK(r.sim()->substeps() == 40);
  // Absent: the defaults.
  CHECK(rig::ConfigFolder::load(config_with_plc("").string()).task.period == std::chrono::milliseconds(1));
  for (const char* bad : {R"({"scan_period_ms": 0})", R"({"scan_period_ms": 5000})", R"({"scan_perod_ms": 1})",
                          R"({"watchdog_ms": "150"})", "[1]"}) {
    INFO(bad);
    CHECK_THROWS_WITH(rig::ConfigFolder::load(config_with_plc(bad).string()), Catch::Contains("plc.json"));
  }
  CHECK_THROWS_WITH(rig::ConfigFolder::load(config_with_plc(R"({"scan_perod_ms": 1})").string()),
                    Catch::Contains("did you mean 'scan_period_ms'"));
  fs::remove_all(dir);
}

TEST_CASE("plug models by name: analytic, dem, surrogate, and an unknown one named with the known", "[rig]") {
  const auto names = rig::plug_models().names();
  CHECK(names == std::vector<std::string>{"analytic", "dem", "surrogate"});
  CHECK_THROWS_WITH(rig::plug_models().make("analitic", test::config().plug_source),
                    Catch::Contains("unknown plug model 'analitic'") && Catch::Contains("analytic, dem, surrogate"));
  rig::WorldChoice w;
  w.plug = "surrogate";
  CHECK(rig::make_world(test::config(), w)->plug().name() == "surrogate");
}

TEST_CASE("the backend is chosen by configuration, and an unknown one is refused", "[rig]") {
  rig::BackendChoice b;
  b.hal = "ethercat";
  CHECK_THROWS_WITH(rig::Rig(test::config(), rig::WorldChoice{}, b), Catch::Contains("unknown backend 'ethercat'"));
  rig::Rig sim(test::config(), rig::WorldChoice{});
  CHECK(sim.sim() != nullptr);
  CHECK(sim.world() != nullptr);
  CHECK(sim.modbus() == nullptr);
  // Plant faults live in the world: with the Modbus backend they belong to the plant-server.
  b.hal = "modbus";
  rig::WorldChoice faulty;
  faulty.faults = {"h_home:stuck_off"};
  CHECK_THROWS_WITH(rig::Rig(test::config(), faulty, b), Catch::Contains("plant-server"));
}

TEST_CASE("a cell record crosses the back door's words bit for bit", "[rig]") {
  plant::CellRecord c;
  c.tray = 2;
  c.row = 11;
  c.column = 5;
  c.fate = plant::Fate::missed_cup;
  c.decided = true;
  c.pick.lifted = true;
  c.pick.stuck_on_needles = true;
  c.pick.mass_lost_fraction = 0.1 + 0.2;  // not a short binary fraction
  c.pick.pull_out_force_n = 2.9034567891234;
  c.pick.grip_force_n = -0.0;
  c.pick.root_damage = 1e-300;
  c.pick.release_speed_mm_s = 123.456;
  c.pick.release_delay_s = 0.0123;
  c.insertion_depth_mm = 34.000000001;
  c.clamp_start_mm = -4.25;
  c.insertion_speed_mm_s = 180.5;
  c.landing_error_mm = 7.77;
  c.swing_deg = -12.5;
  std::uint16_t w[rig::backdoor::kCellWords];
  rig::backdoor::encode_cell(41, c, w);
  plant::CellRecord d;
  REQUIRE(rig::backdoor::decode_cell(41, w, d));
  CHECK(d.tray == 2);
  CHECK(d.row == 11);
  CHECK(d.column == 5);
  CHECK(d.fate == plant::Fate::missed_cup);
  CHECK(d.decided);
  CHECK(d.pick.lifted);
  CHECK_FALSE(d.pick.broken);
  CHECK(d.pick.stuck_on_needles);
  CHECK(d.pick.mass_lost_fraction == c.pick.mass_lost_fraction);
  CHECK(d.pick.pull_out_force_n == c.pick.pull_out_force_n);
  CHECK(std::signbit(d.pick.grip_force_n));
  CHECK(d.pick.root_damage == 1e-300);
  CHECK(d.pick.release_speed_mm_s == c.pick.release_speed_mm_s);
  CHECK(d.pick.release_delay_s == c.pick.release_delay_s);
  CHECK(d.insertion_depth_mm == c.insertion_depth_mm);
  CHECK(d.clamp_start_mm == c.clamp_start_mm);
  CHECK(d.insertion_speed_mm_s == c.insertion_speed_mm_s);
  CHECK(d.landing_error_mm == c.landing_error_mm);
  CHECK(d.swing_deg == c.swing_deg);
  // Another index, or a fate the plant does not have: no record.
  CHECK_FALSE(rig::backdoor::decode_cell(40, w, d));
  w[4] = 99;
  CHECK_FALSE(rig::backdoor::decode_cell(41, w, d));
  std::uint16_t s[4];
  rig::backdoor::encode_u64(0x0123456789ABCDEFull, s);
  CHECK(rig::backdoor::decode_u64(s) == 0x0123456789ABCDEFull);
}

TEST_CASE("a run scored by the plant-server needs lockstep", "[rig]") {
  rig::BackendChoice b;
  b.hal = "modbus";
  b.plant_server = true;
  CHECK_THROWS_WITH(rig::Rig(test::config(), rig::WorldChoice{}, b), Catch::Contains("needs --lockstep"));
}
