#include <catch2/catch.hpp>

#include <vector>

#include "common/config_error.hpp"
#include "plant/fault.hpp"
#include "plant/switch.hpp"

using namespace rowfeed::plant;

namespace {
SwitchParams quiet(double at, SwitchParams::Closes c, double hyst) {
  SwitchParams p;
  p.actuation_mm = at;
  p.closes = c;
  p.hysteresis_mm = hyst;
  p.bounce_toggles = 0;
  return p;
}
// Count signal changes while time runs on at a fixed position.
int changes(Switch& s, double t0, double t1, double pos, double dt = 1e-5) {
  int n = 0;
  bool last = s.signal();
  for (double t = t0; t <= t1; t += dt) {
    s.step(t, pos);
    n += s.signal() != last ? 1 : 0;
    last = s.signal();
  }
  return n;
}
}  // namespace

TEST_CASE("actuation point and hysteresis", "[switch]") {
  Switch s(quiet(10.0, SwitchParams::Closes::at_or_below, 0.5), 1);
  s.reset(0.0, 20.0);
  CHECK_FALSE(s.signal());
  CHECK_FALSE(s.step(0.1, 10.01));
  CHECK(s.step(0.2, 10.0));
  CHECK(s.step(0.3, 10.4));   // inside the hysteresis band: still closed
  CHECK(s.step(0.4, 10.5));
  CHECK_FALSE(s.step(0.5, 10.51));
  CHECK_FALSE(s.step(0.6, 10.2));  // band from the open side: still open
  Switch up(quiet(49.5, SwitchParams::Closes::at_or_above, 0.3), 1);
  up.reset(0.0, 0.0);
  CHECK_FALSE(up.step(0.1, 49.49));
  CHECK(up.step(0.2, 49.5));
  CHECK(up.step(0.3, 49.21));
  CHECK_FALSE(up.step(0.4, 49.19));
}

TEST_CASE("contact bounce: N extra toggles inside the bounce time, ends in the new state", "[switch]") {
  SwitchParams p = quiet(0.0, SwitchParams::Closes::at_or_below, 0.5);
  p.bounce_toggles = 4;
  p.bounce_time_s = 0.002;
  Switch s(p, 42);
  s.reset(0.0, 5.0);
  s.step(1.0, 0.0);  // reaches the point at 1.0 s, makes: 1 change
  CHECK(s.signal());
  const int n = changes(s, 1.0 + 1e-5, 1.0025, -1.0);
  CHECK(n == 4);
  CHECK(s.signal());
  CHECK(changes(s, 1.0025, 1.01, -1.0) == 0);
  SECTION("same seed, same pattern; another seed, another one") {
    auto pattern = [&](std::uint64_t seed) {
      Switch a(p, seed);
      a.reset(0.0, 5.0);
      std::vector<double> at;
      bool last = a.signal();
      a.step(1.0, 0.0);  // the point at 1.0 s
      for (double t = 1.0; t < 1.003; t += 1e-6) {
        a.step(t, -1.0);
        if (a.signal() != last) at.push_back(t);
        last = a.signal();
      }
      return at;
    };
    CHECK(pattern(42) == pattern(42));
    CHECK(pattern(42) != pattern(43));
    CHECK(pattern(42).size() == 5);
  }
}

TEST_CASE("NC wiring reads true while not actuated", "[switch]") {
  SwitchParams p = quiet(0.0, SwitchParams::Closes::at_or_below, 0.5);
  p.normally_closed = true;
  Switch s(p, 1);
  s.reset(0.0, 5.0);
  CHECK(s.signal());
  CHECK_FALSE(s.step(0.1, 0.0));
  CHECK(s.actuated());
}

TEST_CASE("sensor faults at a simulated time", "[switch]") {
  SwitchParams p = quiet(0.0, SwitchParams::Closes::at_or_below, 0.5);
  SECTION("stuck_off from 2 s") {
    Switch s(p, 1);
    s.set_fault({FaultKind::stuck_off, 2.0});
    s.reset(0.0, 0.0);
    CHECK(s.step(1.99, 0.0));
    CHECK_FALSE(s.step(2.0, 0.0));
    CHECK(s.actuated());  // the geometry still says closed
  }
  SECTION("stuck_on") {
    Switch s(p, 1);
    s.set_fault({FaultKind::stuck_on, 0.0});
    s.reset(0.0, 100.0);
    CHECK(s.signal());
  }
  SECTION("broken wire: 0 V for NO and NC") {
    p.normally_closed = true;
    Switch s(p, 1);
    s.set_fault({FaultKind::broken_wire, 0.0});
    s.reset(0.0, 100.0);  // NC, not actuated: would read true
    CHECK_FALSE(s.signal());
  }
}

TEST_CASE("FaultSpec parses NAME:KIND[@T]", "[switch][fault]") {
  auto f = FaultSpec::parse("h_home:stuck_off");
  CHECK(f.target == "h_home");
  CHECK(f.kind == FaultKind::stuck_off);
  CHECK(f.at_s == 0.0);
  f = FaultSpec::parse("rod:slow@2.5");
  CHECK(f.target == "rod");
  CHECK(f.kind == FaultKind::slow);
  CHECK(f.at_s == 2.5);
  CHECK_THROWS_AS(FaultSpec::parse("rod"), rowfeed::ConfigError);
  CHECK_THROWS_AS(FaultSpec::parse("rod:melted"), rowfeed::ConfigError);
  CHECK_THROWS_AS(FaultSpec::parse("rod:slow@"), rowfeed::ConfigError);
  CHECK_THROWS_AS(FaultSpec::parse("rod:slow@-1"), rowfeed::ConfigError);
  CHECK_THROWS_WITH(FaultSpec::parse("rod:melted"), Catch::Contains("melted"));
}

TEST_CASE("splitmix64 reference values", "[switch]") {
  // splitmix64 seeded with 0: first outputs (Vigna's reference implementation)
  SplitMix64 g(0);
  CHECK(g.next() == 0xE220A8397B1DCDAFULL);
  CHECK(g.next() == 0x6E789E6AA1B965F4ULL);
  SplitMix64 u(1);
  for (int i = 0; i < 1000; ++i) {
    const double x = u.uniform();
    REQUIRE(x >= 0.0);
    REQUIRE(x < 1.0);
  }
}

TEST_CASE("a switch's edge is where the position crossed its point, between two updates", "[switch]") {
  Switch s(quiet(0.0, SwitchParams::Closes::at_or_below, 0.5), 1);
  s.reset(0.0, 5.0);
  CHECK(s.edge_s() == -1.0);
  s.step(1.0, -1.0);  // 5 -> -1 mm over the second: crossed 0 at 5/6 s
  CHECK(s.signal());
  CHECK(s.edge_s() == Approx(5.0 / 6.0).epsilon(1e-12));
  s.step(2.0, 1.5);  // lets go past 0.5 (the hysteresis): from -1 to 1.5, at 1.6 s
  CHECK_FALSE(s.signal());
  CHECK(s.edge_s() == Approx(1.6).epsilon(1e-12));
  // The bounce is timed from the crossing: a burst of 2 ms that began at 5/6 s is over at 1 s.
  SwitchParams p = quiet(0.0, SwitchParams::Closes::at_or_below, 0.5);
  p.bounce_toggles = 4;
  Switch b(p, 42);
  b.reset(0.0, 5.0);
  b.step(1.0, -1.0);
  CHECK(b.signal());
  CHECK(b.settled());
}
