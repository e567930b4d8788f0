#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "plant/belt_axis.hpp"
#include "plant/switch.hpp"
#include "profile.hpp"

using namespace rowfeed::plant;

namespace {
constexpr double kDt = 1e-4;
// TIAN et al. 2023 §2.1: 371 mm in ~1 s with 0.25 s start and stop ramps.
const test::Trapezoid kSpreadMove{371.0, 371.0 / 0.75, (371.0 / 0.75) / 0.25};

DriveAxisParams spread_like() {
  DriveAxisParams p;
  p.belt.carriage_mass_kg = 1.0;
  p.belt.min_mm = -5.0;
  p.belt.max_mm = 400.0;
  return p;
}
}  // namespace

TEST_CASE("steps per mm follow from the pulley and the microsteps", "[belt_axis]") {
  DriveAxisParams p;
  // 200 * 8 microsteps per rev over pi * 45.48 mm
  CHECK(p.steps_per_mm() == Approx(1600.0 / (std::numbers::pi * 45.48)).epsilon(1e-12));
  CHECK(p.steps_per_mm() == Approx(11.198).margin(0.001));
}

TEST_CASE("the stable sub-step bound holds the axis 5 % below it and not 5 % above it", "[belt_axis]") {
  // The field jumps one full step and holds: below the limit the rotor's ringing decays,
  // above it the explicit step feeds it until the field's sine caps it (a limit cycle).
  auto ringing_after = [](const DriveAxisParams& p, double dt_s) {
    DriveAxis axis(p, 100.0);
    double worst = 0.0;
    const int n = static_cast<int>(0.3 / dt_s);
    for (int i = 0; i < n; ++i) {
      const auto& s = axis.step(dt_s, {p.motor.microsteps, true, 0.0});
      if (i > n / 2) worst = std::max(worst, std::abs(s.motor.speed_rad_s));
      if (!std::isfinite(s.motor.speed_rad_s)) return 1e9;
    }
    return worst;
  };
  DriveAxisParams spread;  // 1.2 N m, as config/machine.json's spread
  DriveAxisParams strong;  // 3 N m, 6 kg: machine.json's horizontal
  strong.motor.holding_torque_n_m = 3.0;
  strong.belt.carriage_mass_kg = 6.0;
  // 2/w (sqrt(1 + z^2) - z): w = sqrt((3 * 50 + 4e5 r^2) / 6.4e-5) = 2362 rad/s, z = 0.579.
  CHECK(strong.stable_substep_s() == Approx(0.4881e-3).epsilon(2e-3));
  CHECK(spread.stable_substep_s() == Approx(0.5227e-3).epsilon(2e-3));
  for (const DriveAxisParams& p : {spread, strong}) {
    const double limit = p.stable_substep_s();
    CHECK(ringing_after(p, 0.95 * limit) < 1e-3);  // rad/s, from a ring of ~1 rad/s
    CHECK(ringing_after(p, 1.05 * limit) > 10.0);
  }
}

TEST_CASE("trapezoid 371 mm in 1 s arrives with no lost steps", "[belt_axis]") {
  CHECK(kSpreadMove.speed_mm_s == Approx(494.67).margin(0.01));
  CHECK(kSpreadMove.accel_mm_s2 == Approx(1978.7).margin(0.1));
  DriveAxis axis(spread_like());
  double max_lag_mm = 0.0, arrive_s = -1.0;
  for (int i = 1; i <= 15000; ++i) {
    const double t = i * kDt;
    const auto& s = axis.step(kDt, {kSpreadMove.steps(t, axis.steps_per_mm()), true, 0.0});
    max_lag_mm = std::max(max_lag_mm, std::abs(s.commanded_mm - s.position_mm));
    if (arrive_s < 0 && std::abs(s.position_mm - 371.0) < 1.0 && t > 0.5) arrive_s = t;
    REQUIRE(s.lost_steps == 0);
  }
  const auto& s = axis.state();
  INFO("max lag " << max_lag_mm << " mm, arrive " << arrive_s << " s");
  CHECK(s.position_mm == Approx(371.0).margin(1.0));
  CHECK(arrive_s <= kSpreadMove.duration_s() + 0.05);
  CHECK(s.lost_steps == 0);
  CHECK_FALSE(s.at_hard_stop);
  // the belt-stepper lag stays small: 0.5 N m of friction torque is ~25 deg electrical = 0.2 mm
  CHECK(max_lag_mm < 1.0);
}

TEST_CASE("load force beyond pull-out torque / radius: steps lost, carriage lags", "[belt_axis]") {
  DriveAxisParams p = spread_like();
  // pull-out 1.2 N m / 22.74 mm = 52.8 N; 20 N + 40 N resisting exceeds it
  const double limit_n = 1.2 / p.belt.pulley_radius_m();
  CHECK(limit_n == Approx(52.77).margin(0.05));
  p.belt.load_force_n = 60.0;
  DriveAxis axis(p);
  for (int i = 1; i <= 15000; ++i)
    axis.step(kDt, {kSpreadMove.steps(i * kDt, axis.steps_per_mm()), true, 0.0});
  const auto& s = axis.state();
  CHECK(s.lost_steps > 0);
  CHECK(s.lost_steps % 4 == 0);
  CHECK(s.position_mm < s.commanded_mm - 100.0);
  // lost full steps account for the gap: 200 full steps per pi * 45.48 mm, within 2 full steps
  const double mm_per_full_step = std::numbers::pi * 45.48 / 200.0;
  CHECK(s.commanded_mm - s.position_mm == Approx(s.lost_steps * mm_per_full_step).margin(2.0 * mm_per_full_step));
}

TEST_CASE("just below pull-out the same move keeps every step", "[belt_axis]") {
  DriveAxisParams p = spread_like();
  p.belt.load_force_n = 30.0;  // + 2 N friction + 1 kg * 1.98 m/s^2: ~34 N of 52.8 N
  DriveAxis axis(p);
  for (int i = 1; i <= 15000; ++i)
    axis.step(kDt, {kSpreadMove.steps(i * kDt, axis.steps_per_mm()), true, 0.0});
  CHECK(axis.state().lost_steps == 0);
  CHECK(axis.state().position_mm == Approx(371.0).margin(1.0));
}

TEST_CASE("hard end stop: the carriage stops there and the stepper stalls", "[belt_axis]") {
  DriveAxisParams p = spread_like();
  p.belt.max_mm = 300.0;
  DriveAxis axis(p);
  int window = 0, at_stop = 0;
  double max_pos = 0.0;
  for (int i = 1; i <= 15000; ++i) {
    const auto& s = axis.step(kDt, {kSpreadMove.steps(i * kDt, axis.steps_per_mm()), true, 0.0});
    max_pos = std::max(max_pos, s.position_mm);
    if (s.commanded_mm > 310.0 && s.commanded_mm < 360.0) {
      ++window;
      at_stop += s.at_hard_stop ? 1 : 0;
    }
  }
  const auto& s = axis.state();
  CHECK(max_pos == 300.0);
  // the slipping rotor knocks the carriage against the stop again and again
  CHECK(at_stop > 0);
  CHECK(window > 0);
  // at rest the rotor sits on a stable point within 2 full steps (1.43 mm) of the stop
  CHECK(s.position_mm <= 300.0);
  CHECK(s.position_mm >= 300.0 - 2.0 * 0.7144);
  // 71 mm of command went nowhere: 71 mm * 200 / (pi * 45.48) = 99.4 full steps, slips are 4 each
  CHECK(s.lost_steps == Approx(99.4).margin(2.5));
}

TEST_CASE("overload on the way out shows at the home switch on the way back", "[belt_axis]") {
  DriveAxis axis(spread_like());
  Switch home(SwitchParams{}, 7);  // closes at <= 0.5 mm, 0.5 mm hysteresis
  home.set_actuation_mm(0.5);
  double t = 0.0;
  // a slow move (30 mm/s, well inside the pull-in range) so the rotor re-catches the field
  test::Trapezoid out{60.0, 30.0, 300.0};
  for (; t < 2.5; t += kDt) {
    axis.step(kDt, {out.steps(t, axis.steps_per_mm()), true, 0.0});
    home.step(t, axis.state().position_mm);
  }
  REQUIRE(axis.state().lost_steps == 0);
  REQUIRE_FALSE(home.signal());
  test::Trapezoid back{-60.0, 30.0, 300.0, 2.5, 60.0};
  for (; t < 5.5; t += kDt) {
    // on the way home a 150 N knock against the motion for 10 ms: 3x pull-out / radius
    const double snag = (t > 3.5 && t < 3.51) ? 150.0 : 0.0;
    axis.step(kDt, {back.steps(t, axis.steps_per_mm()), true, snag});
    home.step(t, axis.state().position_mm);
  }
  const auto& s = axis.state();
  const auto lost = s.lost_steps;
  const double mm_per_full_step = std::numbers::pi * 45.48 / 200.0;  // 0.714 mm
  CHECK(s.commanded_mm == Approx(0.0).margin(0.1));
  // lost while moving in -: the rotor is ahead of the field by whole slips of 4 full steps
  CHECK(lost < 0);
  CHECK(lost % 4 == 0);
  // commanded 0, real = commanded - lost full steps: the carriage stops short of home
  CHECK(s.position_mm == Approx(-lost * mm_per_full_step).margin(0.5));
  CHECK_FALSE(home.signal());
}

TEST_CASE("vertical axis: gravity, brake when disabled", "[belt_axis]") {
  DriveAxisParams p;
  p.belt.carriage_mass_kg = 3.0;
  p.belt.gravity_fraction = 1.0;
  p.belt.load_force_n = 0.0;
  p.belt.coulomb_friction_n = 3.0;
  p.belt.min_mm = -5.0;
  p.belt.max_mm = 120.0;
  SECTION("enabled: held with the belt stretched by the weight") {
    DriveAxis axis(p);
    for (int i = 0; i < 5000; ++i) axis.step(kDt, {0, true, 0.0});
    const auto& s = axis.state();
    // 3 kg * 9.81 = 29.4 N less up to 3 N of friction; belt 4e5 N/m, rotor lag asin(T/T_h)/50
    CHECK(s.belt_force_n == Approx(-29.4).margin(3.1));
    CHECK(s.position_mm > 0.0);
    CHECK(s.position_mm < 0.8);
    CHECK(s.lost_steps == 0);
  }
  SECTION("disabled with brake: stays") {
    p.belt.brake_when_disabled = true;
    DriveAxis axis(p);
    for (int i = 0; i < 5000; ++i) axis.step(kDt, {0, false, 0.0});
    CHECK(axis.state().position_mm == Approx(0.0).margin(1e-9));
  }
  SECTION("disabled without brake: falls to the lower stop") {
    DriveAxis axis(p);
    double t_hit = -1;
    for (int i = 1; i <= 10000; ++i) {
      axis.step(kDt, {0, false, 0.0});
      if (t_hit < 0 && axis.state().at_hard_stop) t_hit = i * kDt;
    }
    CHECK(axis.state().position_mm == Approx(120.0));
    // free fall of 0.12 m with friction and the rotor + pulley inertia dragged along:
    // a = (m g - F_c) / (m + J / r^2) = 26.4 / (3 + 6.4e-5 / 5.17e-4) = 8.45 m/s^2 -> 0.169 s
    CHECK(t_hit == Approx(0.169).margin(0.01));
  }
}

TEST_CASE("faults: jammed holds the carriage, slow follows 30 % of the pulses", "[belt_axis]") {
  test::Trapezoid mv{100.0, 200.0, 1000.0};
  SECTION("jammed from 0.2 s") {
    DriveAxis axis(spread_like());
    axis.set_fault({FaultKind::jammed, 0.2});
    double at_jam = 0.0;
    for (int i = 1; i <= 10000; ++i) {
      const double t = i * kDt;
      axis.set_time(t);
      axis.step(kDt, {mv.steps(t, axis.steps_per_mm()), true, 0.0});
      if (i == 2000) at_jam = axis.state().position_mm;
    }
    CHECK(at_jam > 10.0);
    CHECK(axis.state().position_mm == Approx(at_jam).margin(0.05));
    CHECK(axis.state().lost_steps > 0);
  }
  SECTION("slow") {
    DriveAxis axis(spread_like());
    axis.set_fault({FaultKind::slow, 0.0});
    for (int i = 1; i <= 10000; ++i) axis.step(kDt, {mv.steps(i * kDt, axis.steps_per_mm()), true, 0.0});
    CHECK(axis.state().position_mm == Approx(30.0).margin(0.5));
    CHECK(axis.state().lost_steps == Approx(0.7 * 100.0 * 200.0 / (std::numbers::pi * 45.48)).margin(1.0));
  }
}
