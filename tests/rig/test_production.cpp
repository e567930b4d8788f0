// rig::run_production: retained data and the production log in one SQLite file; a run stopped
// at a scan (an exception out of the scan hook, as a kill leaves the file) or inside a commit
// continues from the last commit, with every cell logged once. The SIGKILL test of the whole
// binary, on sim and on the plant-server, is crash_resume.py.
#include <catch2/catch.hpp>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include "firmware/retain.hpp"
#include "rig/production.hpp"
#include "support/config.hpp"

namespace fs = std::filesystem;
using namespace rowfeed;

namespace {

struct Stop {};  // thrown from the scan hook: the process "dies" there

fs::path fresh_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("rowfeed_production_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(p.string() + ext);
  return p;
}

rig::ProductionOptions options(const fs::path& file, std::uint64_t seed = 3) {
  rig::ProductionOptions o;
  o.log_path = file.string();
  o.world.trays = 2;
  o.world.seed = seed;
  o.max_time_s = 600;
  return o;
}

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void sql(const fs::path& file, const std::string& statement) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(file.string().c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db, statement.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
}

// What every finished log must show: each of the 144 cells once, the totals per fate equal
// to the counters.
void check_whole(const rig::LogContents& log) {
  std::set<std::tuple<int, int, int>> cells;
  std::map<std::string, long long> totals;
  for (const auto& s : log.seedlings) {
    CHECK(cells.insert({s.tray, s.row, s.column}).second);
    ++totals[s.fate];
  }
  CHECK(cells.size() == 144);
  CHECK(totals == std::map<std::string, long long>(log.counters.begin(), log.counters.end()));
}

std::set<std::tuple<int, int, int>> empties(const rig::LogContents& log) {
  std::set<std::tuple<int, int, int>> e;
  for (const auto& s : log.seedlings)
    if (s.fate == "empty") e.insert({s.tray, s.row, s.column});
  return e;
}

}  // namespace

TEST_CASE("a run stopped mid-row continues from its last commit on the same simulated world", "[production]") {
  const fs::path whole = fresh_file("whole.db"), cut = fresh_file("cut.db");
  const auto ref = rig::run_production(test::config(), options(whole));
  REQUIRE(ref.finished);
  CHECK(ref.rows_done == 24);
  CHECK(ref.rows_interrupted == 0);
  const rig::LogContents ref_log = rig::read_production_log(whole.string());
  check_whole(ref_log);
  for (const auto& s : ref_log.seedlings) CHECK(s.row_end == "done");

  // Stopped 30 s in (tray 1, mid-row) and at 55 s (tray 2), then run to the end.
  REQUIRE(ref.sim_s > 60.0);
  for (double stop_s : {30.0, 55.0}) {
    auto o = options(cut);
    o.after_scan = [stop_s](hal::Duration now, const sequences::FeederProgram&) {
      if (now >= hal::from_seconds(stop_s)) throw Stop{};
    };
    CHECK_THROWS_AS(rig::run_production(test::config(), o), Stop);
  }
  const auto res = rig::run_production(test::config(), options(cut));
  CHECK(res.warm);
  CHECK(res.replayed_segments == 2);
  REQUIRE(res.finished);
  CHECK(res.trays_done == 2);
  CHECK(res.rows_done + res.rows_interrupted == 24);
  CHECK(res.rows_interrupted >= 1);  // a row was in flight at each stop (at most one each)
  CHECK(res.rows_interrupted <= 2);
  const rig::LogContents log = rig::read_production_log(cut.string());
  check_whole(log);
  CHECK(empties(log) == empties(ref_log));  // the same seedlings in the same trays
  CHECK(log.segments.size() == 3);
  // The rows before the first stop were done exactly as in the run never stopped.
  for (std::size_t i = 0; i < log.seedlings.size() && log.seedlings[i].time_s < 29.0; ++i) {
    CHECK(log.seedlings[i].fate == ref_log.seedlings[i].fate);
    CHECK(log.seedlings[i].grip_n == ref_log.seedlings[i].grip_n);
  }
}

TEST_CASE("a finished run started again is not run: the file is left byte for byte", "[production]") {
  const fs::path file = fresh_file("finished.db");
  const auto first = rig::run_production(test::config(), options(file));
  REQUIRE(first.finished);
  REQUIRE_FALSE(first.already_finished);
  const std::string before = bytes(file);
  int scans = 0;
  auto o = options(file);
  o.after_scan = [&scans](hal::Duration, const sequences::FeederProgram&) { ++scans; };
  const auto again = rig::run_production(test::config(), o);
  CHECK(again.warm);
  CHECK(again.already_finished);
  CHECK(again.finished);
  CHECK(scans == 0);
  CHECK(again.segment == first.segment);
  CHECK(again.rows_done == first.rows_done);
  CHECK(again.trays_done == 2);
  CHECK(again.sim_s == Approx(first.sim_s).margin(1e-9));
  CHECK(bytes(file) == before);
  CHECK(rig::read_production_log(file.string()).segments.size() == 1);
}

TEST_CASE("a commit cut short is rolled back whole, and the run goes on from the one before", "[production]") {
  const fs::path f = fresh_file("commit.db");
  auto o = options(f);
  std::optional<rig::RetainedCommit> before_fifth;
  o.inside_commit = [&](int n) {
    if (n == 4) before_fifth = rig::read_production_log(f.string()).retained;  // commit 3's, from another reader
    if (n == 5) throw Stop{};
  };
  CHECK_THROWS_AS(rig::run_production(test::config(), o), Stop);
  const rig::LogContents half = rig::read_production_log(f.string());
  REQUIRE(half.retained);
  REQUIRE(before_fifth);
  // The fourth commit is the last: the fifth's retained image never reached the file.
  CHECK(half.retained->scan > before_fifth->scan);
  const auto res = rig::run_production(test::config(), options(f));
  CHECK(res.warm);
  CHECK(res.finished);
  check_whole(rig::read_production_log(f.string()));
}

TEST_CASE("a file that is not this run's, not a log, or corrupt is refused and left as it is", "[production]") {
  const fs::path f = fresh_file("refuse.db");
  auto first = options(f);
  first.after_scan = [](hal::Duration now, const sequences::FeederProgram&) {
    if (now >= hal::from_seconds(20.0)) throw Stop{};
  };
  CHECK_THROWS_AS(rig::run_production(test::config(), first), Stop);
  const std::string before = bytes(f);

  auto refused = [&](rig::ProductionOptions o, const std::string& why) {
    INFO(why);
    CHECK_THROWS_WITH(rig::run_production(test::config(), o), Catch::Contains(why));
    CHECK(bytes(f) == before);
  };
  refused(options(f, 4), "holds a run of 2 tray(s) of 72 cells, seed 3");
  auto trays = options(f);
  trays.world.trays = 3;
  refused(trays, "holds a run of 2 tray(s)");
  auto recipe = options(f);
  recipe.recipe_file = ROWFEED_SOURCE_DIR "/config/recipes/tray72.json";
  refused(recipe, "a warm start runs the recipe its retained data holds");

  // Another format version, and a retained image of another layout.
  const fs::path other = fresh_file("other.db");
  fs::copy_file(f, other);
  sql(other, "UPDATE meta SET value = 'rowfeed-production-0' WHERE key = 'format'");
  std::string other_before = bytes(other);
  CHECK_THROWS_WITH(rig::run_production(test::config(), options(other)), Catch::Contains("format 'rowfeed-production-0'"));
  CHECK_THROWS_WITH(rig::run_production(test::config(), [&] {
                      auto o = options(other);
                      o.cold = true;  // not even a cold start overwrites a file of another version
                      return o;
                    }()),
                    Catch::Contains("it is left as it is"));
  CHECK(bytes(other) == other_before);
  sql(other, "UPDATE meta SET value = 'rowfeed-production-1' WHERE key = 'format'; "
             "UPDATE retained SET image = replace(image, 'row_in_flight=', 'row_flying=')");
  other_before = bytes(other);
  CHECK_THROWS_AS(rig::run_production(test::config(), options(other)), firmware::RetainError);
  CHECK(bytes(other) == other_before);

  // Not a database; a database with a page overwritten.
  const fs::path text = fresh_file("text.db");
  std::ofstream(text) << "tray,row\n1,2\n";
  CHECK_THROWS_WITH(rig::run_production(test::config(), options(text)), Catch::Contains("not a RowFeed production log") ||
                                                                            Catch::Contains("cannot be read"));
  CHECK(bytes(text) == "tray,row\n1,2\n");
  const fs::path broken = fresh_file("broken.db");
  fs::copy_file(f, broken);
  {
    std::fstream io(broken, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(8192);
    const std::string junk(4096, '\x55');
    io.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const std::string broken_before = bytes(broken);
  CHECK_THROWS_AS(rig::run_production(test::config(), options(broken)), rig::ProductionLogError);
  CHECK(bytes(broken) == broken_before);
}

TEST_CASE("a cold start clears the retained data and the log", "[production]") {
  const fs::path f = fresh_file("cold.db");
  auto first = options(f);
  first.after_scan = [](hal::Duration now, const sequences::FeederProgram&) {
    if (now >= hal::from_seconds(30.0)) throw Stop{};
  };
  CHECK_THROWS_AS(rig::run_production(test::config(), first), Stop);
  REQUIRE_FALSE(rig::read_production_log(f.string()).seedlings.empty());
  auto cold = options(f, 9);  // another world: allowed, since it starts anew
  cold.cold = true;
  const auto res = rig::run_production(test::config(), cold);
  CHECK_FALSE(res.warm);
  CHECK(res.segment == 1);
  const rig::LogContents log = rig::read_production_log(f.string());
  CHECK(log.segments.size() == 1);
  check_whole(log);
  for (const auto& s : log.seedlings) CHECK(s.row_end == "done");
}

TEST_CASE("alarms are logged as raised and cleared, and a restart clears what was still raised", "[production]") {
  // The horizontal drive jams 20 s in: H_LOST_STEPS (or a move timeout) stops the run.
  const fs::path f = fresh_file("alarm.db");
  auto o = options(f);
  o.world.faults = {"horizontal:jammed@20"};
  const auto first = rig::run_production(test::config(), o);
  REQUIRE(first.alarm);
  const std::string name = first.alarm->substr(0, first.alarm->find(':'));
  rig::LogContents log = rig::read_production_log(f.string());
  REQUIRE_FALSE(log.alarms.empty());
  CHECK(log.alarms.front().name == name);
  CHECK(log.alarms.front().event == "raise");
  CHECK(log.alarms.front().time_s >= 20.0);

  // The same world must be named again. An alarm still raised when the controller died (here
  // put in by hand: E-stop pressed) is cleared by the restart; the jammed drive (the
  // world's fault) then stops the machine again in its homing.
  CHECK_THROWS_WITH(rig::run_production(test::config(), options(f)), Catch::Contains("faults horizontal:jammed@20"));
  sql(f, "INSERT INTO alarms(seq, name, event, text, time_s, segment) SELECT MAX(seq) + 1, 'ESTOP', 'raise', "
         "'emergency stop', 21.0, 1 FROM alarms");
  const auto second = rig::run_production(test::config(), o);
  CHECK(second.warm);
  REQUIRE(second.alarm);
  CHECK_THAT(*second.alarm, Catch::Contains("HORIZONTAL_HOME_TIMEOUT"));
  log = rig::read_production_log(f.string());
  std::map<std::string, std::string> last;  // each alarm's last event
  int restart_clears = 0;
  for (const auto& a : log.alarms) {
    last[a.name] = a.event;
    if (a.event == "clear" && a.text.find("cleared by the controller's restart") != std::string::npos) {
      CHECK(a.name == "ESTOP");
      ++restart_clears;
    }
  }
  CHECK(restart_clears == 1);
  CHECK(last["ESTOP"] == "clear");
  CHECK(last[name] == "clear");  // the program clears a supervision alarm as it stops
}

TEST_CASE("a second controller on a log in use is refused, and the file is free again once the first stops",
          "[production]") {
  const fs::path f = fresh_file("locked.db");
  auto first = options(f);
  bool tried = false;
  first.after_scan = [&](hal::Duration now, const sequences::FeederProgram&) {
    if (!tried && now >= hal::from_seconds(5.0)) {
      tried = true;
      const std::string before = bytes(f);
      CHECK_THROWS_WITH(rig::run_production(test::config(), options(f)), Catch::Contains("another controller"));
      auto cold = options(f);
      cold.cold = true;  // not even a cold start clears a log in use
      CHECK_THROWS_WITH(rig::run_production(test::config(), cold), Catch::Contains("another controller"));
      CHECK(bytes(f) == before);
    }
    if (now >= hal::from_seconds(10.0)) throw Stop{};
  };
  CHECK_THROWS_AS(rig::run_production(test::config(), first), Stop);
  CHECK(tried);
  const auto res = rig::run_production(test::config(), options(f));  // the first has let go
  CHECK(res.warm);
}
