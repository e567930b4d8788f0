// The PTO pulse generator: profile times from kinematics, exact pulse counts, blending, stop,
// reference seek, limits.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>

#include "hal/sim/pulse_generator.hpp"
#include "hal/sim/sim_clock.hpp"

using rowfeed::hal::AxisError;
using rowfeed::hal::Duration;
using rowfeed::hal::from_seconds;
using rowfeed::hal::to_seconds;
using rowfeed::hal::sim::AxisLimits;
using rowfeed::hal::sim::PulseGenerator;
using rowfeed::hal::sim::SimClock;
using namespace std::chrono_literals;

namespace {
// 200 full steps x 8 microsteps per rev of a 45.48 mm pulley (TIAN et al. 2023 §2.1).
const double kPpm = 1600.0 / (M_PI * 45.48);
const AxisLimits kLimits{kPpm, 1000.0, 5000.0};
constexpr Duration kSub = 100us;

// Run sub-steps until standstill; returns the time the generator first reported not busy.
Duration run_until_idle(PulseGenerator& g, Duration t, Duration limit = 100s) {
  while (g.status().busy && t < limit) {
    t += kSub;
    g.advance_to(t);
  }
  return t;
}
}  // namespace

TEST_CASE("SimClock jumps to each deadline and never goes back", "[sim][clock]") {
  SimClock c;
  CHECK(c.now() == 0ns);
  CHECK(c.wait_until(1ms) == 1ms);
  CHECK(c.now() == 1ms);
  CHECK(c.wait_until(500us) == 1ms);
  CHECK(c.wait_until(1001ms) == 1001ms);
}

TEST_CASE("a short move is a triangle: T = 2 sqrt(d / a), exact pulse count", "[sim][pto]") {
  // 100 mm at 500 mm/s, 2000 mm/s^2: the two ramps would need 2 * v^2 / (2a) = 125 mm > 100 mm,
  // so the speed peaks at sqrt(a d) = 447.2 mm/s and T = 2 sqrt(0.05 s^2) = 0.4472 s
  // (not 0.45 s: the trapezoid 0.25 + 0.2 + 0.25 of the brief would need 125 mm).
  PulseGenerator g(kLimits);
  g.move_absolute(0ns, 100.0, 500.0, 2000.0);
  const std::int64_t target = std::llround(100.0 * kPpm);
  const double d_mm = static_cast<double>(target) / kPpm;  // the distance actually commanded
  const double T = 2.0 * std::sqrt(d_mm / 2000.0);
  CHECK(T == Approx(0.44721).epsilon(1e-3));

  g.advance_to(from_seconds(T / 2));
  CHECK(g.status().commanded_speed_mm_s == Approx(std::sqrt(2000.0 * d_mm)).epsilon(1e-9));
  CHECK(g.status().commanded_position_mm == Approx(d_mm / 2).margin(1.0 / kPpm));

  g.advance_to(from_seconds(T) - 1us);
  CHECK(g.status().busy);
  CHECK_FALSE(g.status().done);
  g.advance_to(from_seconds(T) + 1us);
  CHECK_FALSE(g.status().busy);
  CHECK(g.status().done);
  CHECK(g.pulses() == target);
  CHECK(g.motion_end() == from_seconds(T) + 1us);  // idle: last evaluated time
}

TEST_CASE("a long move is a trapezoid with the computed ramp and cruise", "[sim][pto]") {
  SECTION("200 mm at 500 mm/s, 2000 mm/s^2: 0.25 s ramps + 0.15 s cruise = 0.65 s") {
    const AxisLimits lim{10.0, 1000.0, 5000.0};  // 10 pulses/mm: every figure is exact
    PulseGenerator g(lim);
    g.move_absolute(0ns, 200.0, 500.0, 2000.0);
    CHECK(g.motion_end() == 650ms);
    g.advance_to(250ms);  // end of ramp: v^2 / 2a = 62.5 mm
    CHECK(g.exact_pulses() == Approx(625.0).margin(1e-9));
    CHECK(g.status().commanded_speed_mm_s == Approx(500.0));
    g.advance_to(325ms);  // mid cruise
    CHECK(g.status().commanded_position_mm == Approx(100.0).margin(0.1));
    g.advance_to(649ms);
    CHECK(g.status().busy);
    g.advance_to(650ms);
    CHECK_FALSE(g.status().busy);
    CHECK(g.pulses() == 2000);
  }
  SECTION("TIAN et al. 2023's spread sizing: 371 mm in 1 s with 0.25 s ramps") {
    // v = L / (1 - 0.25) = 494.67 mm/s, a = v / 0.25 s = 1978.7 mm/s^2.
    const double v = 371.0 / 0.75, a = v / 0.25;
    PulseGenerator g(kLimits);
    g.move_absolute(0ns, 371.0, v, a);
    const double d = static_cast<double>(std::llround(371.0 * kPpm)) / kPpm;
    CHECK(to_seconds(g.motion_end()) == Approx(d / v + v / a).margin(1e-9));
    CHECK(to_seconds(g.motion_end()) == Approx(1.0).margin(1e-3));
    run_until_idle(g, 0ns);
    CHECK(g.pulses() == std::llround(371.0 * kPpm));
  }
}

TEST_CASE("pulse counts do not drift", "[sim][pto]") {
  SECTION("a 1000 s jog issues exactly one pulse per ms at 1 kHz") {
    // 10 pulses/mm, 100 mm/s = 1000 pulses/s; ramp 0.1 s at 1000 mm/s^2 covers 50 pulses.
    PulseGenerator g({10.0, 1000.0, 5000.0});
    g.move_velocity(0ns, 100.0, 1000.0);
    std::int64_t prev = g.advance_to(100ms);
    CHECK(prev == 50);
    bool each_one = true;
    for (Duration t = 101ms; t <= 1000s; t += 1ms) {
      const std::int64_t c = g.advance_to(t);
      // 50.0 + k exactly: llround may take the lower or upper neighbour at a .5 but never
      // skips or repeats a pulse, so each 1 ms step is exactly one pulse.
      each_one = each_one && (c - prev == 1);
      prev = c;
    }
    CHECK(each_one);
    CHECK(prev == 50 + 999900);
  }
  SECTION("thousands of blended random moves, then home to 0: back on pulse 0") {
    PulseGenerator g(kLimits);
    std::mt19937_64 rng(42);
    Duration t{0};
    for (int i = 0; i < 2000; ++i) {
      // Raw integer draws mapped by hand (no std distributions: libraries differ).
      const double target = static_cast<double>(rng() % 40000) / 100.0;  // 0 .. 400 mm
      const double speed = 50.0 + static_cast<double>(rng() % 950);
      const double accel = 200.0 + static_cast<double>(rng() % 4800);
      const int scans = 1 + static_cast<int>(rng() % 300);  // interrupt mid-move
      g.move_absolute(t, target, speed, accel);
      for (int k = 0; k < scans * 10; ++k) g.advance_to(t += kSub);
    }
    g.move_absolute(t, 0.0, 700.0, 3000.0);
    run_until_idle(g, t, t + 100s);
    CHECK(g.pulses() == 0);
    CHECK(g.status().commanded_position_mm == 0.0);
  }
  SECTION("n relative moves of d mm end on n * round(d * ppm)") {
    PulseGenerator g(kLimits);
    Duration t{0};
    for (int i = 0; i < 50; ++i) {
      g.move_relative(t, 12.34, 400.0, 3000.0);
      t = run_until_idle(g, t);
    }
    CHECK(g.pulses() == 50 * std::llround(12.34 * kPpm));
  }
}

TEST_CASE("a new command blends from the present speed", "[sim][pto]") {
  const AxisLimits lim{10.0, 1000.0, 5000.0};
  SECTION("reversal: brake, then a triangle back") {
    PulseGenerator g(lim);
    g.move_absolute(0ns, 200.0, 500.0, 2000.0);
    g.advance_to(300ms);  // 62.5 + 25 = 87.5 mm at 500 mm/s
    CHECK(g.status().commanded_position_mm == Approx(87.5).margin(0.1));
    g.move_absolute(300ms, 50.0, 500.0, 2000.0);
    // Braking 500 mm/s at 2000 mm/s^2 takes 0.25 s and 62.5 mm: turns at 150 mm at 0.55 s,
    // then 100 mm back as a triangle: 0.4472 s.
    CHECK(to_seconds(g.motion_end()) == Approx(0.55 + 2 * std::sqrt(0.05)).margin(1e-6));
    double vmax_jump = 0.0, v_prev = g.status().commanded_speed_mm_s, x_max = 0.0;
    Duration t = 300ms;
    while (g.status().busy) {
      g.advance_to(t += kSub);
      const auto s = g.status();
      vmax_jump = std::max(vmax_jump, std::fabs(s.commanded_speed_mm_s - v_prev));
      v_prev = s.commanded_speed_mm_s;
      x_max = std::max(x_max, s.commanded_position_mm);
    }
    CHECK(vmax_jump <= 2000.0 * 100e-6 * 1.0001);  // speed continuous: a * dt per sub-step
    CHECK(x_max == Approx(150.0).margin(0.1));
    CHECK(g.pulses() == 500);
  }
  SECTION("faster on the way: no stop, speed rises continuously") {
    PulseGenerator g(lim);
    g.move_absolute(0ns, 300.0, 200.0, 2000.0);
    g.advance_to(200ms);  // cruising at 200 mm/s since 0.1 s, at 10 + 20 = 30 mm
    CHECK(g.status().commanded_position_mm == Approx(30.0).margin(0.1));
    g.move_absolute(200ms, 300.0, 500.0, 2000.0);
    g.advance_to(250ms);
    CHECK(g.status().commanded_speed_mm_s == Approx(300.0).margin(1e-9));
    // 0.15 s ramp 200 -> 500 (52.5 mm), decel 62.5 mm, cruise 155 mm at 500 = 0.31 s.
    CHECK(to_seconds(g.motion_end()) == Approx(0.2 + 0.15 + 0.31 + 0.25).margin(1e-6));
  }
  SECTION("slower on the way: ramps down to the new cruise speed") {
    PulseGenerator g(lim);
    g.move_absolute(0ns, 300.0, 500.0, 2000.0);
    g.advance_to(250ms);
    g.move_absolute(250ms, 300.0, 100.0, 2000.0);
    g.advance_to(350ms);
    CHECK(g.status().commanded_speed_mm_s == Approx(300.0).margin(1e-9));
    run_until_idle(g, 350ms);
    CHECK(g.pulses() == 3000);
  }
}

TEST_CASE("stop ramps down and reports done", "[sim][pto]") {
  PulseGenerator g({10.0, 1000.0, 5000.0});
  g.move_velocity(0ns, -400.0, 4000.0);  // 0.1 s ramp, 20 mm
  g.advance_to(600ms);                   // 20 + 400 * 0.5 = 220 mm backwards
  CHECK(g.status().commanded_position_mm == Approx(-220.0).margin(0.1));
  CHECK(g.status().busy);
  CHECK_FALSE(g.status().done);
  g.stop(600ms, 2000.0);  // 0.2 s, 40 mm
  CHECK(g.motion_end() == 800ms);
  run_until_idle(g, 600ms);
  CHECK(g.status().done);
  CHECK(g.pulses() == -2600);
  CHECK(g.status().commanded_speed_mm_s == 0.0);
}

TEST_CASE("limits and bad commands", "[sim][pto]") {
  PulseGenerator g({10.0, 500.0, 2000.0});
  g.move_absolute(0ns, 100.0, 600.0, 1000.0);
  CHECK(g.status().error);
  CHECK(g.status().code == AxisError::bad_command);
  CHECK_FALSE(g.status().busy);
  g.reset_error();
  CHECK_FALSE(g.status().error);
  g.move_absolute(0ns, 100.0, 500.0, 2000.0);  // at the limits exactly: accepted
  CHECK_FALSE(g.status().error);
  g.advance_to(200ms);  // 40 mm at 400 mm/s, accelerating
  g.move_velocity(200ms, 100.0, 0.0);  // refused -> ramps down at the 2000 mm/s^2 limit
  CHECK(g.status().code == AxisError::bad_command);
  CHECK(g.status().busy);
  CHECK(g.motion_end() == 400ms);
  run_until_idle(g, 200ms);
  CHECK_FALSE(g.status().done);
  CHECK(g.status().commanded_position_mm == Approx(80.0).margin(0.1));  // 40 + 400^2/4000
  g.set_position(1s, 5.0);
  CHECK(g.status().homed);
  CHECK(g.status().commanded_position_mm == 5.0);
  g.move_velocity(1s, 10.0, 100.0);
  g.set_position(1100ms, 0.0);  // refused while busy
  CHECK(g.status().code == AxisError::bad_command);
}

TEST_CASE("reference seek latches the switch, returns to it, and gives up after max travel",
          "[sim][pto]") {
  const double ppm = 10.0;
  SECTION("switch found") {
    PulseGenerator g({ppm, 1000.0, 5000.0});
    g.set_position(0ns, 100.0);  // believed at 100 mm; the switch closes below 37.3 mm
    g.home(0ns, -50.0, 1000.0, 0.0, 500.0);
    Duration t{0};
    std::int64_t latch = 0;
    while (g.status().busy && t < 10s) {
      g.advance_to(t += kSub);
      const bool on = g.pulses() <= -627;
      if (on && g.seeking()) latch = g.pulses();
      g.reference(t, on);
    }
    CHECK(latch == -627);
    CHECK(g.status().done);
    CHECK(g.status().homed);
    CHECK_FALSE(g.status().error);
    CHECK(g.pulses() == latch);
    CHECK(g.status().commanded_position_mm == 0.0);
    // 62.7 mm at 50 mm/s + the ramps and the 1.25 mm overrun back: ~1.3 s, not more than 1.5 s
    CHECK(to_seconds(t) == Approx(62.7 / 50.0 + 0.05 + 0.1).margin(0.2));
  }
  SECTION("switch never closes") {
    PulseGenerator g({ppm, 1000.0, 5000.0});
    g.home(0ns, 80.0, 1600.0, 0.0, 300.0);
    Duration t{0};
    while (g.status().busy && t < 20s) {
      g.advance_to(t += kSub);
      g.reference(t, false);
    }
    CHECK(g.status().error);
    CHECK(g.status().code == AxisError::reference_lost);
    CHECK_FALSE(g.status().done);
    CHECK_FALSE(g.status().homed);
    // 300 mm of search (+ at most one sub-step) and the 80^2 / 3200 = 2 mm ramp-down
    CHECK(g.status().commanded_position_mm == Approx(302.0).margin(0.1));
  }
}
