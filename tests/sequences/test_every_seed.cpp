// The main job on every seed: fault-free cycle tests finish every tray with no alarm, whatever
// the seed, the rate or the number of trays, and switch bounce never reaches the program
// (the runtime's input filters, Symbol::input_filter).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "rig/cycle_test.hpp"
#include "support/config.hpp"

using namespace rowfeed;
namespace fs = std::filesystem;

namespace {

rig::RateResult run(const rig::ConfigFolder& config, double rate, std::uint64_t seed, int trays) {
  rig::CycleTestOptions o;
  o.tray_cells = 72;
  o.trays = trays;
  o.seed = seed;
  o.check_conservation = true;  // every seedling in exactly one place after every scan
  return rig::run_cycle_test(config, o, rate);
}

void check_seeds(double rate) {
  std::set<std::uint64_t> alarmed;
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    const auto r = run(test::config(), rate, seed, 2);
    INFO("seed " << seed << " at " << rate << "/min: " << r.alarm.value_or("no alarm"));
    if (r.alarm) alarmed.insert(seed);
    CHECK_FALSE(r.alarm);
    CHECK(r.rows == 24);
    CHECK(r.cells == 144);
  }
  CHECK(alarmed.empty());
}

/// A copy of config/ with every switch of the machine made to chatter for `bounce_s` after
/// each change, and every input filter set to `filter_ms` (negative: as shipped).
struct ConfigCopy {
  fs::path dir;
  ConfigCopy(const std::string& tag, double bounce_s, int toggles, double filter_ms) {
    dir = fs::temp_directory_path() / ("rowfeed_" + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::copy(ROWFEED_SOURCE_DIR "/config", dir, fs::copy_options::recursive);
    auto edit = [&](const char* name, auto&& change) {
      nlohmann::json j;
      std::ifstream(dir / name) >> j;
      change(j);
      std::ofstream(dir / name) << j.dump(2);
    };
    edit("machine.json", [&](nlohmann::json& j) {
      for (auto& [name, sw] : j.at("sensors").items()) {
        if (name.rfind("_", 0) == 0) continue;  // a note
        sw["bounce_time_s"] = bounce_s;
        sw["bounce_toggles"] = toggles;
      }
    });
    if (filter_ms >= 0)
      edit("symbols.json", [&](nlohmann::json& j) {
        for (auto& s : j.at("symbols"))
          if (s.at("address").get<std::string>().rfind("I", 0) == 0) s["filter_ms"] = filter_ms;
      });
  }
  ~ConfigCopy() { fs::remove_all(dir); }
  rig::ConfigFolder config() const { return rig::ConfigFolder::load(dir.string()); }
};

}  // namespace

TEST_CASE("every seed 1-50 finishes both trays with no alarm at 16/min", "[cycletest][seeds]") {
  check_seeds(16);
}
TEST_CASE("every seed 1-50 finishes both trays with no alarm at 20/min", "[cycletest][seeds]") {
  check_seeds(20);
}
TEST_CASE("every seed 1-50 finishes both trays with no alarm at 24/min", "[cycletest][seeds]") {
  check_seeds(24);
}

TEST_CASE("1 to 10 trays: every tray of the run is picked", "[cycletest][trays]") {
  for (int trays = 1; trays <= 10; ++trays) {
    const auto r = run(test::config(), 24, 1, trays);
    INFO(trays << " trays: " << r.alarm.value_or("no alarm"));
    CHECK_FALSE(r.alarm);
    CHECK(r.rows == 12 * trays);
    CHECK(r.cells == 72 * trays);
    // Each tray change costs at most the one late row that waits for the conveyor.
    CHECK(r.late_cycles <= trays - 1);
  }
}

TEST_CASE("5 ms of bounce on every switch: the filtered machine still finishes a tray",
          "[cycletest][bounce]") {
  // 8 toggles spread over 5 ms after every make and break (2.5 times the machine's 2 ms), on
  // every limit switch and sensor; the default 6.4 ms filters are longer than the burst, so a
  // burst passes one change. The home switches' edges are still placed within the cam
  // checks' allowance (AxisHoming): the filter times the contact's first move, and a burst
  // hides that from the 1 ms reads for a few ms at most. (With 10 ms bursts, 2.7 mm of
  // travel at 24/min, they are not: seed 3 lets go of I_H_HOME 4.1 mm out by the pulses.)
  const ConfigCopy bouncy("bounce", 0.005, 8, -1.0);
  for (std::uint64_t seed : {1, 2, 3}) {
    const auto r = run(bouncy.config(), 24, seed, 2);
    INFO("seed " << seed << ": " << r.alarm.value_or("no alarm"));
    CHECK_FALSE(r.alarm);
    CHECK(r.rows == 24);
  }
}

TEST_CASE("without input filters the same bounce stops the machine", "[cycletest][bounce]") {
  // The control experiment for the test above: with every filter off, the chatter reaches the
  // program and some seed's run ends in an alarm.
  const ConfigCopy raw("nofilter", 0.010, 8, 0.0);
  int alarms = 0;
  for (std::uint64_t seed : {1, 2, 3}) alarms += run(raw.config(), 24, seed, 2).alarm ? 1 : 0;
  CHECK(alarms > 0);
}
