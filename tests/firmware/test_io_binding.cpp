#include <catch2/catch.hpp>

#include "fakes.hpp"
#include "firmware/io_binding.hpp"
#include "common/config_error.hpp"

using namespace rowfeed;
using namespace rowfeed::firmware;
using namespace std::chrono_literals;
using test::addr;
using test::FakeBackend;

namespace {
struct Rig {
  hal::SymbolTable table = test::test_symbols();
  FakeBackend backend;
  Rig() { backend.populate(table, {"horizontal", "vertical"}); }
};
}  // namespace

TEST_CASE("io binding: a symbol or axis the backend lacks is named", "[io]") {
  Rig rig;
  ProcessImage img(rig.table);
  rig.backend.din.erase("I_START");
  rig.backend.aout.erase("AQ_VALVE_PCT");
  try {
    IoBinding io(rig.backend, img, {"horizontal", "spread"});
    FAIL("no throw");
  } catch (const rowfeed::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("I_START") && Catch::Contains("I1.2") &&
                             Catch::Contains("AQ_VALVE_PCT") && Catch::Contains("spread"));
    CHECK_THAT(e.what(), !Catch::Contains("horizontal"));
  }
}

TEST_CASE("io binding: read brings HAL inputs into I and AIW", "[io]") {
  Rig rig;
  ProcessImage img(rig.table);
  IoBinding io(rig.backend, img, {});
  rig.backend.din["I_START"]->v = true;
  rig.backend.din["I_H_HOME"]->v = true;
  rig.backend.ain["AI_ROD_MM"]->v = 37.625;
  io.read(0ms, 1ms);
  CHECK(rig.backend.reads == 1);
  CHECK(img.get_byte(addr("IB1")) == 0x04);
  CHECK(img.get_byte(addr("IB0")) == 0x01);
  CHECK(img.real("AI_ROD_MM").get() == 37.625);

  // A forced input keeps its forced value whatever the HAL delivers.
  img.force("I_START", 0.0);
  img.force("AI_ROD_MM", 50.0);
  io.read(1ms, 1ms);
  CHECK_FALSE(img.bit("I_START").get());
  CHECK(img.real("AI_ROD_MM").get() == 50.0);
  img.unforce_all();
  io.read(2ms, 1ms);
  CHECK(img.bit("I_START").get());
  CHECK(img.real("AI_ROD_MM").get() == 37.625);
}

TEST_CASE("io binding: write sends Q and AQW, forces win over the program", "[io]") {
  Rig rig;
  ProcessImage img(rig.table);
  IoBinding io(rig.backend, img, {});
  img.bit("Q_ROD_EXTEND") = true;
  img.real("AQ_SPEED_PCT") = 62.5;
  img.force("Q_DRIVES_ENABLE", 1.0);
  img.bit("Q_DRIVES_ENABLE") = false;  // the program tries to switch it off
  io.write(0ms, 1ms);
  REQUIRE(rig.backend.sent.size() == 1);
  const auto& s = rig.backend.sent.back();
  CHECK(s.digital.at("Q_ROD_EXTEND"));
  CHECK(s.digital.at("Q_DRIVES_ENABLE"));
  CHECK_FALSE(s.digital.at("Q_LAMP_FAULT"));
  CHECK(s.analog.at("AQ_SPEED_PCT") == 62.5);
}

TEST_CASE("io binding: the safe state sends safe values and stops the axes", "[io][safe]") {
  Rig rig;
  ProcessImage img(rig.table);
  IoBinding io(rig.backend, img, {"horizontal", "vertical"});
  io.set_stop_decel("vertical", 800.0);
  img.bit("Q_ROD_EXTEND") = true;
  img.bit("Q_DRIVES_ENABLE") = true;
  img.real("AQ_SPEED_PCT") = 62.5;
  img.real("AQ_VALVE_PCT") = 80.0;
  img.force("Q_ROD_EXTEND", 1.0);  // even a force does not beat the safe state
  auto& h = io.axis("horizontal");
  h.move_absolute(120.0, 400.0, 2000.0);

  io.enter_safe_state();
  CHECK(io.in_safe_state());
  io.write(0ms, 1ms);
  const auto& s = rig.backend.sent.back();
  CHECK_FALSE(s.digital.at("Q_ROD_EXTEND"));
  CHECK_FALSE(s.digital.at("Q_DRIVES_ENABLE"));
  CHECK(s.digital.at("Q_LAMP_FAULT"));  // its safe value is ON
  CHECK(s.analog.at("AQ_SPEED_PCT") == 0.0);
  CHECK(s.analog.at("AQ_VALVE_PCT") == 12.5);

  const auto& fh = *rig.backend.axes["horizontal"];
  const auto& fv = *rig.backend.axes["vertical"];
  CHECK(fh.log == std::vector<std::string>{"move_absolute", "stop"});
  CHECK(fh.last_decel == IoBinding::kDefaultStopDecelMmS2);
  CHECK(fv.log == std::vector<std::string>{"stop"});
  CHECK(fv.last_decel == 800.0);

  // Latched: entering again does not stop again; motion is dropped, stop and reset pass.
  io.enter_safe_state();
  h.move_relative(10.0, 100.0, 1000.0);
  h.move_velocity(50.0, 1000.0);
  h.home(-50.0, 500.0, 0.0, 600.0);
  h.reset_error();
  CHECK(fh.log == std::vector<std::string>{"move_absolute", "stop", "reset_error"});
  io.write(1ms, 1ms);
  CHECK(rig.backend.sent.back().digital.at("Q_LAMP_FAULT"));

  io.leave_safe_state();
  h.move_relative(10.0, 100.0, 1000.0);
  CHECK(fh.log.back() == "move_relative");
  io.write(2ms, 1ms);
  CHECK(rig.backend.sent.back().digital.at("Q_ROD_EXTEND"));  // the force again
  CHECK(rig.backend.sent.back().analog.at("AQ_VALVE_PCT") == 80.0);
}

TEST_CASE("io binding: axes and backend reset", "[io]") {
  Rig rig;
  ProcessImage img(rig.table);
  IoBinding io(rig.backend, img, {"vertical"});
  CHECK_THROWS_WITH(io.axis("horizontal"), Catch::Contains("horizontal") && Catch::Contains("vertical"));
  CHECK_THROWS_AS(io.set_stop_decel(0.0), rowfeed::ConfigError);
  CHECK(io.axis_names() == std::vector<std::string>{"vertical"});

  CHECK(io.reset_backend().ok());
  CHECK(rig.backend.deactivations == 0);  // healthy: nothing to do
  rig.backend.fail(hal::ErrorKind::connection, "link down");
  CHECK_FALSE(io.backend_status().ok());
  const auto st = io.reset_backend();
  CHECK(st.ok());
  CHECK(st.state == hal::State::active);
  CHECK(rig.backend.deactivations == 1);
  CHECK(rig.backend.activations == 1);
}

TEST_CASE("io binding: input filters hold back a change until it has lasted the filter time",
          "[io][filter]") {
  // I_H_HOME has no filter_ms: the S7-200 SMART default, 6.4 ms. I_START is set to 0.2 ms.
  auto j = nlohmann::json::parse(R"({"symbols": [
    {"name": "I_H_HOME", "address": "I0.0", "type": "BOOL"},
    {"name": "I_START",  "address": "I1.2", "type": "BOOL", "filter_ms": 0.2},
    {"name": "I_ESTOP_OK", "address": "I1.4", "type": "BOOL", "filter_ms": 0}
  ]})");
  const auto table = hal::SymbolTable::from_json(j, "t");
  CHECK(table.at("I_H_HOME").input_filter == 6400us);
  FakeBackend backend;
  backend.populate(table, {});
  ProcessImage img(table);
  IoBinding io(backend, img, {});
  auto& home = backend.din["I_H_HOME"]->v;
  auto& start = backend.din["I_START"]->v;
  auto& estop = backend.din["I_ESTOP_OK"]->v;
  io.read(0ms, 1ms);  // the first read takes every input as it is
  CHECK_FALSE(img.bit("I_H_HOME").get());

  // A 3 ms pulse (a contact chattering) never reaches the image.
  home = true;
  for (int ms = 1; ms <= 3; ++ms) {
    io.read(Duration(ms * 1ms), 1ms);
    CHECK_FALSE(img.bit("I_H_HOME").get());
  }
  home = false;
  for (int ms = 4; ms <= 20; ++ms) {
    io.read(Duration(ms * 1ms), 1ms);
    CHECK_FALSE(img.bit("I_H_HOME").get());
  }
  // A change that lasts: read true at 21..27 ms, taken at the first read 6.4 ms after the first
  // (28 ms: 7 ms after 21).
  home = true;
  for (int ms = 21; ms <= 27; ++ms) {
    io.read(Duration(ms * 1ms), 1ms);
    INFO(ms << " ms");
    CHECK_FALSE(img.bit("I_H_HOME").get());
  }
  io.read(28ms, 1ms);
  CHECK(img.bit("I_H_HOME").get());
  // One read of the old state starts the count again.
  home = false;
  io.read(29ms, 1ms);
  home = true;
  io.read(30ms, 1ms);
  home = false;
  for (int ms = 31; ms <= 37; ++ms) io.read(Duration(ms * 1ms), 1ms);
  CHECK(img.bit("I_H_HOME").get());  // 31..37: 6 ms since 31
  io.read(38ms, 1ms);
  CHECK_FALSE(img.bit("I_H_HOME").get());

  // 0.2 ms at 1 ms scans: the second read that sees the change; 0: the first.
  start = true;
  estop = true;
  io.read(40ms, 1ms);
  CHECK_FALSE(img.bit("I_START").get());
  CHECK(img.bit("I_ESTOP_OK").get());
  io.read(41ms, 1ms);
  CHECK(img.bit("I_START").get());
}

TEST_CASE("io binding: the time a change began, before its bounce and its filter", "[io][filter]") {
  auto j = nlohmann::json::parse(R"({"symbols": [{"name": "I_H_HOME", "address": "I0.0", "type": "BOOL"}]})");
  const auto table = hal::SymbolTable::from_json(j, "t");
  FakeBackend backend;
  backend.populate(table, {});
  ProcessImage img(table);
  IoBinding io(backend, img, {});
  auto& home = backend.din["I_H_HOME"]->v;
  auto read_to = [&](int from_ms, int to_ms, bool v) {
    home = v;
    for (int ms = from_ms; ms <= to_ms; ++ms) io.read(Duration(ms * 1ms), 1ms);
  };
  read_to(0, 9, false);
  CHECK(io.input_edge_time("I_H_HOME") == 0ms);
  // Made at 10 ms, bouncing back at 11: taken at 19 (6.4 ms after 12), begun at 10.
  read_to(10, 10, true);
  read_to(11, 11, false);
  read_to(12, 18, true);
  CHECK_FALSE(img.bit("I_H_HOME").get());
  read_to(19, 19, true);
  CHECK(img.bit("I_H_HOME").get());
  CHECK(io.input_edge_time("I_H_HOME") == 10ms);
  // Broken at 30, a bounce at 31: begun at 30.
  read_to(30, 30, false);
  read_to(31, 31, true);
  read_to(32, 39, false);
  CHECK_FALSE(img.bit("I_H_HOME").get());
  CHECK(io.input_edge_time("I_H_HOME") == 30ms);
  // A glitch at 50, then the old state for 19 ms (beyond two filter times): the change that
  // follows at 70 began at 70, not 50.
  read_to(50, 50, true);
  read_to(51, 69, false);
  read_to(70, 77, true);
  CHECK(img.bit("I_H_HOME").get());
  CHECK(io.input_edge_time("I_H_HOME") == 70ms);
  CHECK_THROWS_WITH(io.input_edge_time("I_NONE"), Catch::Contains("'I_NONE' is not a bound digital input"));
}

TEST_CASE("symbol table: filter_ms takes the S7-200 SMART's filter times, on digital inputs only",
          "[io][filter]") {
  auto table_with = [](const std::string& entry) {
    return hal::SymbolTable::from_json(nlohmann::json::parse(R"({"symbols": [)" + entry + "]}"),
                                       "symbols.json");
  };
  CHECK(table_with(R"({"name": "I_A", "address": "I0.0", "type": "BOOL", "filter_ms": 12.8})")
            .at("I_A")
            .input_filter == 12800us);
  CHECK(table_with(R"({"name": "I_A", "address": "I0.0", "type": "BOOL", "filter_ms": 0.4})")
            .at("I_A")
            .input_filter == 400us);
  for (const char* bad : {R"({"name": "I_A", "address": "I0.0", "type": "BOOL", "filter_ms": 5})",
                          R"({"name": "I_A", "address": "I0.0", "type": "BOOL", "filter_ms": -6.4})",
                          R"({"name": "I_A", "address": "I0.0", "type": "BOOL", "filter_ms": "6.4"})"}) {
    INFO(bad);
    CHECK_THROWS_WITH(table_with(bad), Catch::Contains("symbols[0] (I_A)") && Catch::Contains("filter_ms") &&
                                           Catch::Contains("12.8"));
  }
  CHECK_THROWS_WITH(table_with(R"({"name": "Q_A", "address": "Q0.0", "type": "BOOL", "filter_ms": 6.4})"),
                    Catch::Contains("only for digital inputs"));
}
