#include <catch2/catch.hpp>

#include "fakes.hpp"
#include "firmware/io_binding.hpp"
#include "hal/config_error.hpp"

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
  } catch (const hal::ConfigError& e) {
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
  CHECK_THROWS_AS(io.set_stop_decel(0.0), hal::ConfigError);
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
