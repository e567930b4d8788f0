// The simulation backend: the map is checked, the HAL devices reach the plant, the scan loop
// is deterministic, the backdoor works.
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "common/config_error.hpp"
#include "hal/sim/backdoor.hpp"
#include "hal/sim/sim_backend.hpp"
#include "plant/analytic_plug.hpp"
#include "plant/world.hpp"
#include "hal/sim/sim_clock.hpp"
#include "hal/symbol_table.hpp"

using rowfeed::ConfigError;
using rowfeed::load_json_file;
using namespace rowfeed::hal;
using namespace rowfeed::hal::sim;
using namespace std::chrono_literals;
using Catch::Matchers::Contains;

namespace {

const SymbolTable& symbols() {
  static const SymbolTable t = SymbolTable::load(ROWFEED_SOURCE_DIR "/config/symbols.json");
  return t;
}
nlohmann::json sim_config() { return load_json_file(ROWFEED_SOURCE_DIR "/config/sim.json"); }

std::unique_ptr<rowfeed::plant::World> world(int cells = 72, std::uint64_t seed = 1) {
  return std::make_unique<rowfeed::plant::World>(rowfeed::plant::MachineParams{}, rowfeed::plant::SeedlingModels{},
                                                 std::make_unique<rowfeed::plant::AnalyticPlugModel>(),
                                                 rowfeed::plant::WorldOptions{cells, 1, seed, {}});
}

// The backend with a one-tray world of its own (the world outlives the backend).
struct SimUnderTest {
  std::unique_ptr<rowfeed::plant::World> w;
  std::unique_ptr<SimBackend> backend;
  SimBackend* operator->() { return backend.get(); }
  SimBackend& operator*() { return *backend; }
};

SimUnderTest make(const nlohmann::json& cfg, std::uint64_t seed = 1) {
  SimUnderTest s{world(72, seed), nullptr};
  s.backend = std::make_unique<SimBackend>(symbols(), cfg, *s.w);
  return s;
}

constexpr Duration kScan = 2ms;

// One PLC scan: read -> program -> write, then the clock jumps to the next scan.
struct Runner {
  SimBackend& b;
  SimClock clock;
  void scan(const std::function<void()>& program = [] {}) {
    const Duration now = clock.now();
    b.read(now, kScan);
    program();
    b.write(now, kScan);
    clock.wait_until(now + kScan);
  }
  // Scans until `cond` holds at the top of a scan (after read) or `limit` scans ran.
  int scan_until(const std::function<bool()>& cond, int limit) {
    for (int i = 0; i < limit; ++i) {
      const Duration now = clock.now();
      b.read(now, kScan);
      if (cond()) return i;
      b.write(now, kScan);
      clock.wait_until(now + kScan);
    }
    return -1;
  }
};

std::string init_error(const nlohmann::json& cfg) {
  auto b = make(cfg);
  const Status s = b->init();
  CHECK(s.state == State::error);
  CHECK(s.error == ErrorKind::config);
  return s.message;
}

}  // namespace

TEST_CASE("config/sim.json wires every symbol of config/symbols.json", "[sim][backend]") {
  auto b = make(sim_config());
  CHECK(b->status().state == State::unconfigured);
  CHECK(b->digital_input("I_H_HOME") == nullptr);  // no devices before init
  const Status s = b->init();
  INFO(s.message);
  REQUIRE(s.ok());
  CHECK(s.state == State::inactive);
  for (const Symbol* sym : symbols().in_area(Area::input)) CHECK(b->digital_input(sym->name));
  for (const Symbol* sym : symbols().in_area(Area::output)) CHECK(b->digital_output(sym->name));
  for (const Symbol* sym : symbols().in_area(Area::analog_input))
    CHECK(b->analog_input(sym->name));
  CHECK(b->pulse_axis("horizontal"));
  CHECK(b->pulse_axis("vertical"));
  CHECK(b->pulse_axis("spread"));
  CHECK(b->pulse_axis("lateral") == nullptr);
  CHECK(b->activate().state == State::active);
  // Pulses per mm are the machine's: 1600 microsteps / (pi * 45.48 mm) = 11.198 (TIAN et al. 2023).
  CHECK(b->generator("horizontal")->limits().pulses_per_mm == Approx(11.1985).epsilon(1e-4));
  CHECK(b->substep() == std::chrono::microseconds(250));
}

TEST_CASE("init refuses a bad map and names the key", "[sim][backend]") {
  SECTION("the machine refuses a tray size at construction") {
    CHECK_THROWS_AS(world(96), ConfigError);
  }
  SECTION("unknown plant signal") {
    auto cfg = sim_config();
    cfg["inputs"]["I_H_HOME"] = "h_hom";
    const std::string m = init_error(cfg);
    CHECK_THAT(m, Contains("sim config: inputs.I_H_HOME"));
    CHECK_THAT(m, Contains("'h_hom'"));
    CHECK_THAT(m, Contains("h_home"));  // the list of known signals
  }
  SECTION("unknown output signal") {
    auto cfg = sim_config();
    cfg["outputs"]["Q_ROD_EXTEND"] = "rod_extnd";
    CHECK_THAT(init_error(cfg), Contains("outputs.Q_ROD_EXTEND"));
  }
  SECTION("unknown symbol") {
    auto cfg = sim_config();
    cfg["inputs"]["I_H_HOMEE"] = "h_home";
    const std::string m = init_error(cfg);
    CHECK_THAT(m, Contains("inputs.I_H_HOMEE"));
    CHECK_THAT(m, Contains("I_H_HOME"));  // nearest
  }
  SECTION("symbol in the wrong area") {
    auto cfg = sim_config();
    cfg["inputs"]["Q_LAMP_RUN"] = "h_home";
    CHECK_THAT(init_error(cfg), Contains("inputs.Q_LAMP_RUN"));
  }
  SECTION("a symbol left unmapped") {
    auto cfg = sim_config();
    cfg["outputs"].erase("Q_LAMP_RUN");
    CHECK_THAT(init_error(cfg), Contains("outputs.Q_LAMP_RUN"));
  }
  SECTION("two outputs on one plant signal") {
    auto cfg = sim_config();
    cfg["outputs"]["Q_LAMP_RUN"] = "rod_extend";
    const std::string m = init_error(cfg);
    CHECK_THAT(m, Contains("plant signal 'rod_extend' is already driven by"));
    CHECK_THAT(m, Contains("Q_ROD_EXTEND"));
    CHECK_THAT(m, Contains("Q_LAMP_RUN"));
  }
  SECTION("axis: unknown plant axis, reference, key; limits; pulse rate") {
    auto cfg = sim_config();
    cfg["axes"]["horizontal"]["plant"] = "lateral";
    CHECK_THAT(init_error(cfg), Contains("axes.horizontal.plant"));
    cfg = sim_config();
    cfg["axes"]["vertical"]["reference"] = "v_hom";
    CHECK_THAT(init_error(cfg), Contains("axes.vertical.reference"));
    cfg = sim_config();
    cfg["axes"]["spread"]["max_sped_mm_s"] = 3;
    CHECK_THAT(init_error(cfg), Contains("sim config: axes.spread.max_sped_mm_s: unknown key 'max_sped_mm_s' "
                                         "(did you mean 'max_speed_mm_s'?)"));
    cfg = sim_config();
    cfg["axes"]["spread"]["max_accel_mm_s2"] = -1;
    CHECK_THAT(init_error(cfg), Contains("axes.spread.max_accel_mm_s2"));
    // 10 m/s at 11.2 pulses/mm = 112 kHz: beyond the 100 kHz PTO of an S7-200 SMART ST CPU.
    cfg = sim_config();
    cfg["axes"]["horizontal"]["max_speed_mm_s"] = 10000;
    CHECK_THAT(init_error(cfg), Contains("axes.horizontal.max_speed_mm_s"));
  }
  SECTION("plant sub-step: a number of us, above 0, below 0.6 of the axes' stability limit") {
    auto cfg = sim_config();
    cfg["plant_substep_us"] = 100;
    auto b = make(cfg);
    REQUIRE(b->init().ok());
    CHECK(b->substep() == std::chrono::microseconds(100));
    cfg.erase("plant_substep_us");
    auto d = make(cfg);
    REQUIRE(d->init().ok());
    CHECK(d->substep() == SimBackend::kDefaultSubstep);
    // The default axes' limit is 0.488 ms (DriveAxisParams::stable_substep_s): 292 us at most.
    cfg["plant_substep_us"] = 292;
    CHECK(make(cfg)->init().ok());
    cfg["plant_substep_us"] = 293;
    CHECK_THAT(init_error(cfg), Contains("sim config: plant_substep_us: 293 us is above 0.6 of the belt axes' "
                                         "stability limit 488 us (at most 292 us)"));
    // A belt ten times stiffer: the horizontal axis's limit drops to 0.269 ms, and the default
    // 250 us is refused as well.
    rowfeed::plant::MachineParams stiff;
    stiff.horizontal.belt.belt_stiffness_n_per_m *= 10.0;
    rowfeed::plant::World w(stiff, rowfeed::plant::SeedlingModels{}, std::make_unique<rowfeed::plant::AnalyticPlugModel>(),
                            rowfeed::plant::WorldOptions{72, 1, 1, {}});
    auto defaults = sim_config();
    defaults.erase("plant_substep_us");
    SimBackend on_stiff(symbols(), defaults, w);
    const Status st = on_stiff.init();
    CHECK(st.state == State::error);
    CHECK_THAT(st.message, Contains("plant_substep_us: 250 us (the default) is above 0.6 of the belt axes' "
                                    "stability limit 270 us (at most 161 us)"));
    for (const nlohmann::json& bad : {nlohmann::json(0), nlohmann::json(-250), nlohmann::json("250"),
                                      nlohmann::json(5000), nlohmann::json(nullptr)}) {
      INFO(bad.dump());
      cfg["plant_substep_us"] = bad;
      CHECK_THAT(init_error(cfg), Contains("sim config: plant_substep_us"));
    }
  }
  SECTION("unknown top-level key") {
    auto cfg = sim_config();
    cfg["imputs"] = nlohmann::json::object();
    CHECK_THAT(init_error(cfg), Contains("sim config: imputs: unknown key 'imputs' (did you mean 'inputs'?)"));
    // '_' keys are notes, at the top, in a section and in an axis.
    cfg = sim_config();
    cfg["_comment"] = "x";
    cfg["inputs"]["_note"] = "y";
    cfg["axes"]["spread"]["_why"] = "z";
    CHECK(make(cfg)->init().state == State::inactive);
  }
  SECTION("a failed init cannot be activated or deactivated into service") {
    auto cfg = sim_config();
    cfg["inputs"]["I_H_HOME"] = "h_hom";
    auto b = make(cfg);
    b->init();
    CHECK(b->activate().state == State::error);
    CHECK(b->deactivate().state == State::error);
    CHECK(b->digital_input("I_V_HOME") == nullptr);
  }
}

TEST_CASE("a horizontal jog moves the real carriage until the home switch reads true",
          "[sim][backend]") {
  auto b = make(sim_config());
  REQUIRE(b->init().ok());
  REQUIRE(b->activate().ok());
  Runner r{*b, {}};
  DigitalInput& home = *b->digital_input("I_H_HOME");
  DigitalOutput& enable = *b->digital_output("Q_DRIVES_ENABLE");
  PulseAxis& h = *b->pulse_axis("horizontal");

  r.scan();
  CHECK(home.value());  // the machine starts at A
  r.scan([&] {
    enable.set(true);
    h.move_velocity(200.0, 2000.0);
  });
  for (int i = 0; i < 249; ++i) r.scan();  // 0.5 s: 0.1 s ramp (10 mm) + 0.4 s at 200 mm/s
  r.scan([&] { h.stop(2000.0); });         // 10 mm more
  for (int i = 0; i < 150; ++i) r.scan();
  const auto& st = b->state();
  CHECK_FALSE(home.value());
  CHECK(h.status().done);
  CHECK(h.status().commanded_position_mm == Approx(100.0).margin(0.5));
  // The carriage follows through the belt: within 1 mm of the pulses at standstill.
  CHECK(st.horizontal.position_mm == Approx(h.status().commanded_position_mm).margin(1.0));
  CHECK(st.horizontal.lost_steps == 0);

  r.scan([&] { h.move_velocity(-100.0, 2000.0); });
  const int scans = r.scan_until([&] { return home.value(); }, 2000);
  REQUIRE(scans > 0);
  // ~100 mm at 100 mm/s: about 1 s = 500 scans.
  CHECK(scans * 2e-3 == Approx(1.0 + 0.025).margin(0.05));
  // The switch makes at 0.5 mm; a scan (2 ms = 0.2 mm) and a contact bounce (<= 2 ms) late.
  CHECK(st.horizontal.position_mm <= 0.5);
  CHECK(st.horizontal.position_mm >= 0.5 - 0.2 - 0.2 - 0.1);
  h.stop(5000.0);
  b->write(r.clock.now(), kScan);
  r.clock.wait_until(r.clock.now() + kScan);
  for (int i = 0; i < 60; ++i) r.scan();  // the belt rings out in ~50 ms
  CHECK(h.status().done);
  CHECK(st.horizontal.speed_mm_s == Approx(0.0).margin(1.0));
  // 100 mm/s braked at 5000 mm/s^2: 1 mm past the switch; the carriage rests there (held by
  // friction and the 20 N belt load, within 0.5 mm of the pulses), far from the -5 mm stop.
  CHECK(h.status().commanded_position_mm == Approx(-0.9).margin(0.4));
  CHECK(st.horizontal.position_mm == Approx(h.status().commanded_position_mm).margin(0.5));
}

TEST_CASE("home() seeks the plant's switch as the RPS input", "[sim][backend]") {
  auto b = make(sim_config());
  REQUIRE(b->init().ok());
  REQUIRE(b->activate().ok());
  Runner r{*b, {}};
  PulseAxis& h = *b->pulse_axis("horizontal");
  r.scan([&] {
    b->digital_output("Q_DRIVES_ENABLE")->set(true);
    h.move_absolute(80.0, 400.0, 3000.0);
  });
  r.scan_until([&] { return h.status().done; }, 1000);
  r.scan([&] { h.home(-50.0, 1000.0, 0.0, 800.0); });
  const int scans = r.scan_until([&] { return !h.status().busy; }, 3000);
  REQUIRE(scans > 0);
  CHECK(h.status().done);
  CHECK(h.status().homed);
  CHECK(h.status().commanded_position_mm == 0.0);
  CHECK(b->digital_input("I_H_HOME")->value());
  // The carriage stands where the switch made (0.5 mm), within the belt's lag.
  CHECK(b->state().horizontal.position_mm == Approx(0.5).margin(0.3));

  SECTION("a dead switch: reference_lost after the search distance") {
    SimBackdoor door(*b);
    door.inject("h_home:stuck_off");
    r.scan([&] { h.move_absolute(100.0, 400.0, 3000.0); });
    r.scan_until([&] { return h.status().done; }, 1000);
    r.scan([&] { h.home(-50.0, 1000.0, 0.0, 150.0); });
    r.scan_until([&] { return !h.status().busy; }, 5000);
    CHECK(h.status().error);
    CHECK(h.status().code == AxisError::reference_lost);
    // 150 mm of search from 100 mm: the carriage hit the hard stop at -5 mm and stalled.
    CHECK(b->state().horizontal.position_mm == Approx(-5.0).margin(1.0));
    CHECK(b->state().horizontal.lost_steps != 0);  // stalled against the stop
  }
}

TEST_CASE("backdoor: panel, holds, outputs, link failure, deactivate", "[sim][backend]") {
  auto b = make(sim_config());
  REQUIRE(b->init().ok());
  SimBackdoor door(*b);
  Runner r{*b, {}};
  // Inactive: outputs at their safe values, whatever the program asks.
  r.scan([&] { b->digital_output("Q_LAMP_RUN")->set(true); });
  CHECK_FALSE(door.output("Q_LAMP_RUN"));
  CHECK(door.output("Q_LAMP_FAULT"));  // safe: true in symbols.json
  CHECK(door.panel().lamp_fault);
  REQUIRE(b->activate().ok());
  r.scan([&] { b->digital_output("Q_LAMP_FAULT")->set(false); });
  CHECK(door.output("Q_LAMP_RUN"));  // still requested from the first scan
  CHECK_FALSE(door.panel().lamp_fault);

  CHECK(door.input("I_ESTOP_OK"));  // NC loop healthy by default
  CHECK_FALSE(door.input("I_START"));
  door.set_panel("start", true);
  door.set_panel("panel.estop_ok", false);
  r.scan();
  CHECK(b->digital_input("I_START")->value());
  CHECK_FALSE(b->digital_input("I_ESTOP_OK")->value());
  CHECK_THROWS_AS(door.set_panel("lamp_run", true), ConfigError);

  CHECK(door.input("I_H_HOME"));
  door.hold_input("I_H_HOME", false);
  door.hold_analog("AI_ROD_MM", 33.0);
  r.scan();
  CHECK_FALSE(b->digital_input("I_H_HOME")->value());
  CHECK(b->analog_input("AI_ROD_MM")->value() == 33.0);
  door.release_all();
  r.scan();
  CHECK(b->digital_input("I_H_HOME")->value());
  CHECK(b->analog_input("AI_ROD_MM")->value() == Approx(0.0).margin(0.5));
  CHECK_THROWS_WITH(door.hold_input("I_H_HOM", true), Contains("I_H_HOME"));
  CHECK_THROWS_AS(door.release("AI_ROD"), ConfigError);
  CHECK_THROWS_AS(door.inject("h_home:melted"), ConfigError);

  // A lost link: error, inputs frozen, outputs safe; only deactivate + activate clear it.
  door.fail_link(ErrorKind::connection, "simulated link loss");
  CHECK(b->status().state == State::error);
  CHECK(b->status().error == ErrorKind::connection);
  CHECK(door.output("Q_LAMP_FAULT"));
  door.set_panel("start", false);
  r.scan([&] { b->digital_output("Q_LAMP_RUN")->set(true); });
  CHECK(b->digital_input("I_START")->value());  // frozen
  CHECK_FALSE(door.output("Q_LAMP_RUN"));
  CHECK(b->activate().state == State::error);
  CHECK(b->deactivate().ok());
  CHECK(b->activate().ok());
  r.scan();
  CHECK_FALSE(b->digital_input("I_START")->value());
  CHECK_FALSE(door.output("Q_LAMP_RUN"));  // deactivate reset the request to safe

  // deactivate() stops a moving axis at its maximum deceleration.
  PulseAxis& v = *b->pulse_axis("vertical");
  r.scan([&] {
    b->digital_output("Q_DRIVES_ENABLE")->set(true);
    v.move_velocity(300.0, 3000.0);
  });
  for (int i = 0; i < 100; ++i) r.scan();
  REQUIRE(v.status().busy);
  b->deactivate();
  CHECK_FALSE(door.output("Q_DRIVES_ENABLE"));
  const auto* g = b->generator("vertical");
  // 300 mm/s at the 4000 mm/s^2 limit: 75 ms.
  CHECK(g->motion_end() - b->plant_time() <= 75ms + 1us);
  for (int i = 0; i < 40; ++i) r.scan();
  CHECK_FALSE(v.status().busy);
}

TEST_CASE("a 4 s scan loop is bit-identical for the same seed", "[sim][backend]") {
  const auto run = [](std::uint64_t seed) {
    auto b = make(sim_config(), seed);
    REQUIRE(b->init().ok());
    REQUIRE(b->activate().ok());
    Runner r{*b, {}};
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the bits of everything seen
    const auto mix = [&h](const void* p, std::size_t n) {
      const auto* c = static_cast<const unsigned char*>(p);
      for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
    };
    PulseAxis& hor = *b->pulse_axis("horizontal");
    PulseAxis& ver = *b->pulse_axis("vertical");
    PulseAxis& spr = *b->pulse_axis("spread");
    for (int k = 0; k < 2000; ++k) {  // 2 ms scans: long enough for the 150 mm homing at 80 mm/s
      r.scan([&] {
        b->digital_output("Q_DRIVES_ENABLE")->set(true);
        if (k == 1) hor.move_absolute(150.0, 600.0, 4000.0);
        if (k == 1) spr.move_absolute(200.0, 700.0, 3000.0);
        if (k == 200) ver.move_absolute(50.0, 400.0, 3000.0);
        b->digital_output("Q_ROD_EXTEND")->set(k >= 400 && k < 700);
        b->digital_output("Q_ROD_RETRACT")->set(k >= 700);
        if (k == 500) hor.home(-80.0, 2000.0, 0.0, 800.0);
        if (k == 600) spr.move_absolute(0.0, 700.0, 3000.0);
        b->digital_output("Q_TRAY_ADVANCE")->set(k >= 800 && k < 810);
        for (const Symbol* s : symbols().in_area(Area::input)) {
          const bool v = b->digital_input(s->name)->value();
          mix(&v, 1);
        }
        const double rod = b->analog_input("AI_ROD_MM")->value();
        mix(&rod, sizeof rod);
        for (PulseAxis* a : {&hor, &ver, &spr}) {
          const double p = a->status().commanded_position_mm;
          mix(&p, sizeof p);
        }
      });
      const auto& st = b->state();
      for (double x : {st.horizontal.position_mm, st.horizontal.speed_mm_s,
                       st.vertical.position_mm, st.spread.position_mm, st.rod.rod_mm,
                       st.claw.tip_gap_mm, st.claw.tip_z_mm})
        mix(&x, sizeof x);
    }
    // The run did something: homed, rod back in, claws gathered.
    CHECK(hor.status().homed);
    CHECK(b->state().rod.rod_mm < 1.0);
    CHECK(spr.status().commanded_position_mm == 0.0);
    return std::pair{h, b->substeps()};
  };
  const auto a = run(7);
  const auto b = run(7);
  CHECK(a.first == b.first);
  CHECK(a.second == 16000u);  // 4 s / 250 us, the default sub-step
  CHECK(b.second == a.second);
}
