#include <catch2/catch.hpp>

#include "firmware/iec.hpp"

using namespace rowfeed::firmware;
using namespace std::chrono_literals;

namespace {
constexpr Duration ms(long long n) { return Duration{n * 1'000'000}; }
}  // namespace

TEST_CASE("TON: Q after IN held for PT, ET counts and stops at PT", "[iec][ton]") {
  TON t;
  // 1 ms scans, PT = 5 ms: Q on the scan at t = 5 ms (ET 0,1,...,5).
  for (int k = 0; k <= 4; ++k) {
    INFO("t = " << k << " ms");
    CHECK_FALSE(t(true, 5ms, ms(k)));
    CHECK(t.et == ms(k));
  }
  CHECK(t(true, 5ms, ms(5)));
  CHECK(t.et == 5ms);
  CHECK(t(true, 5ms, ms(9)));
  CHECK(t.et == 5ms);  // stops at PT
  CHECK_FALSE(t(false, 5ms, ms(10)));
  CHECK(t.et == 0ms);
}

TEST_CASE("TON: IN dropping before PT gives no Q and resets ET", "[iec][ton]") {
  TON t;
  for (int k = 0; k <= 3; ++k) t(true, 5ms, ms(k));
  CHECK(t.et == 3ms);
  CHECK_FALSE(t(false, 5ms, ms(4)));
  CHECK(t.et == 0ms);
  // A new rise times from scratch: Q at 5 + 5 = 10 ms, not earlier.
  for (int k = 5; k <= 9; ++k) CHECK_FALSE(t(true, 5ms, ms(k)));
  CHECK(t(true, 5ms, ms(10)));
}

TEST_CASE("TON: PT = 0 makes Q follow IN at once", "[iec][ton]") {
  TON t;
  CHECK(t(true, 0ms, ms(0)));
  CHECK(t.et == 0ms);
  CHECK_FALSE(t(false, 0ms, ms(1)));
  CHECK(t(true, 0ms, ms(2)));
  CHECK(t(true, -3ms, ms(3)));  // negative PT counts as 0
}

TEST_CASE("TOF: Q held PT after IN falls", "[iec][tof]") {
  TOF t;
  CHECK_FALSE(t(false, 5ms, ms(0)));  // never on: Q false, ET 0
  CHECK(t.et == 0ms);
  CHECK(t(true, 5ms, ms(1)));
  // IN falls at 2 ms: Q stays true through 6 ms, falls at 7 ms.
  for (int k = 2; k <= 6; ++k) {
    INFO("t = " << k << " ms");
    CHECK(t(false, 5ms, ms(k)));
    CHECK(t.et == ms(k - 2));
  }
  CHECK_FALSE(t(false, 5ms, ms(7)));
  CHECK(t.et == 5ms);
  CHECK_FALSE(t(false, 5ms, ms(20)));
  CHECK(t.et == 5ms);  // ET holds PT until IN rises
  CHECK(t(true, 5ms, ms(21)));
  CHECK(t.et == 0ms);
}

TEST_CASE("TOF: a rise during the delay cancels it, PT = 0 follows IN", "[iec][tof]") {
  TOF t;
  t(true, 5ms, ms(0));
  t(false, 5ms, ms(1));
  t(false, 5ms, ms(3));
  CHECK(t(true, 5ms, ms(4)));
  CHECK(t.et == 0ms);
  // The delay restarts at the next fall (5 ms): Q falls at 10 ms, not at 6 ms.
  CHECK(t(false, 5ms, ms(5)));
  CHECK(t(false, 5ms, ms(9)));
  CHECK_FALSE(t(false, 5ms, ms(10)));

  TOF z;
  CHECK(z(true, 0ms, ms(0)));
  CHECK_FALSE(z(false, 0ms, ms(1)));
}

TEST_CASE("TP: a pulse of exactly PT, not retriggerable while running", "[iec][tp]") {
  TP p;
  // Rising edge at 0 ms: Q for t in [0, 5) ms.
  CHECK(p(true, 5ms, ms(0)));
  CHECK(p(false, 5ms, ms(1)));  // IN may fall
  CHECK(p(true, 5ms, ms(2)));   // a new edge while running: ignored
  CHECK(p(true, 5ms, ms(4)));
  CHECK(p.et == 4ms);
  CHECK_FALSE(p(true, 5ms, ms(5)));  // ends at 0 + PT, not at 2 + PT
  CHECK(p.et == 5ms);                // ET holds PT while IN stays true
  CHECK_FALSE(p(true, 5ms, ms(8)));  // IN held: no second pulse
  CHECK(p.et == 5ms);
  CHECK_FALSE(p(false, 5ms, ms(9)));
  CHECK(p.et == 0ms);                // IN false after the pulse: ET back to 0
  CHECK(p(true, 5ms, ms(10)));       // a fresh edge: a new pulse
  CHECK(p(false, 5ms, ms(14)));
  CHECK_FALSE(p(false, 5ms, ms(15)));
  CHECK(p.et == 0ms);
}

TEST_CASE("TP: PT = 0 gives no pulse", "[iec][tp]") {
  TP p;
  CHECK_FALSE(p(true, 0ms, ms(0)));
  CHECK_FALSE(p(false, 0ms, ms(1)));
  CHECK_FALSE(p(true, 0ms, ms(2)));
  CHECK(p.et == 0ms);
}

TEST_CASE("R_TRIG and F_TRIG: one-scan pulses, first-scan behaviour", "[iec][trig]") {
  SECTION("R_TRIG: TRUE on the first scan is an edge (memory starts FALSE)") {
    R_TRIG r;
    CHECK(r(true));
    CHECK_FALSE(r(true));
    CHECK_FALSE(r(false));
    CHECK(r(true));
    CHECK_FALSE(r(true));
  }
  SECTION("R_TRIG: FALSE on the first scan gives nothing") {
    R_TRIG r;
    CHECK_FALSE(r(false));
    CHECK(r(true));
  }
  SECTION("F_TRIG: FALSE on the first scan does not fire") {
    F_TRIG f;
    CHECK_FALSE(f(false));
    CHECK_FALSE(f(false));
    CHECK_FALSE(f(true));
    CHECK(f(false));
    CHECK_FALSE(f(false));
  }
  SECTION("F_TRIG: TRUE on the first scan, then FALSE, fires once") {
    F_TRIG f;
    CHECK_FALSE(f(true));
    CHECK(f(false));
    CHECK_FALSE(f(false));
  }
}

TEST_CASE("CTU: counts rising edges, reset dominant, saturates at +32767", "[iec][ctu]") {
  CTU c;
  CHECK_FALSE(c(false, false, 3));
  CHECK_FALSE(c(true, false, 3));  // 1
  CHECK_FALSE(c(true, false, 3));  // held: still 1
  CHECK(c.cv == 1);
  c(false, false, 3);
  c(true, false, 3);  // 2
  c(false, false, 3);
  CHECK(c(true, false, 3));  // 3 >= PV
  CHECK(c.cv == 3);
  CHECK_FALSE(c(true, true, 3));  // reset wins
  CHECK(c.cv == 0);
  CHECK_FALSE(c(false, true, 3));
  // CU held high across the end of reset is not an edge.
  c(true, true, 3);
  c(true, false, 3);
  CHECK(c.cv == 0);

  CTU big;
  for (int k = 0; k < 32770; ++k) {
    big(true, false, 100);
    big(false, false, 100);
  }
  CHECK(big.cv == kIntMax);
  CHECK(big.q);
}

TEST_CASE("CTD: load, count down, Q at CV <= 0, saturates at -32768", "[iec][ctd]") {
  CTD c;
  CHECK_FALSE(c(false, true, 2));  // load 2
  CHECK(c.cv == 2);
  c(true, false, 2);  // 1
  c(false, false, 2);
  CHECK(c(true, false, 2));  // 0 -> Q
  CHECK(c.cv == 0);
  c(false, false, 2);
  c(true, false, 2);
  CHECK(c.cv == -1);

  CTD low;
  low(false, true, -32766);
  for (int k = 0; k < 5; ++k) {
    low(true, false, 0);
    low(false, false, 0);
  }
  CHECK(low.cv == kIntMin);
  low(false, true, 100000);  // PV beyond INT is clamped
  CHECK(low.cv == kIntMax);
}

TEST_CASE("CTUD: up and down, simultaneous edges cancel, reset beats load", "[iec][ctud]") {
  CTUD c;
  auto out = c(false, false, false, true, 2);  // load 2
  CHECK(c.cv == 2);
  CHECK(out.qu);
  CHECK_FALSE(out.qd);
  c(false, false, false, false, 2);
  out = c(true, true, false, false, 2);  // both edges: no change
  CHECK(c.cv == 2);
  c(false, false, false, false, 2);
  c(false, true, false, false, 2);
  c(false, false, false, false, 2);
  out = c(false, true, false, false, 2);
  CHECK(c.cv == 0);
  CHECK(out.qd);
  CHECK_FALSE(out.qu);
  c(false, false, false, false, 2);
  out = c(true, false, false, false, 2);
  CHECK(c.cv == 1);
  CHECK_FALSE(out.qu);
  CHECK_FALSE(out.qd);
  out = c(false, false, true, true, 2);  // reset and load together: reset wins
  CHECK(c.cv == 0);
  CHECK(c.qd);
}

TEST_CASE("SR is set dominant, RS is reset dominant", "[iec][bistable]") {
  SR sr;
  RS rs;
  CHECK(sr(true, true));
  CHECK_FALSE(rs(true, true));
  CHECK(sr(false, false));  // latched
  CHECK_FALSE(sr(false, true));
  CHECK(rs(true, false));
  CHECK(rs(false, false));  // latched
  CHECK_FALSE(rs(false, true));
}
