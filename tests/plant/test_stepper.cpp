#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "plant/stepper.hpp"

using namespace rowfeed::plant;

namespace {
constexpr double kDt = 1e-4;
constexpr double kPi = std::numbers::pi;
constexpr double kFullStepRad = 2.0 * kPi / 200.0;  // 1.8 deg

// Rotor + a 45.48 mm pulley, no other load.
const StepperState& run(Stepper& m, double seconds, const StepperInputs& in) {
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int i = 0; i < n; ++i) m.step(kDt, in);
  return m.state();
}
}  // namespace

TEST_CASE("pull-out torque is flat to the corner speed, then ~1/omega", "[stepper]") {
  Stepper m(StepperParams{});
  const double corner = 600.0 * 2.0 * kPi / 60.0;
  CHECK(m.pullout_torque_n_m(0.0) == Approx(1.2));
  CHECK(m.pullout_torque_n_m(0.99 * corner) == Approx(1.2));
  CHECK(m.pullout_torque_n_m(2.0 * corner) == Approx(0.6));
  CHECK(m.pullout_torque_n_m(-4.0 * corner) == Approx(0.3));
  CHECK(m.microstep_angle_rad() == Approx(kFullStepRad / 8.0));
}

TEST_CASE("rotor follows a slow command to the microstep", "[stepper]") {
  Stepper m(StepperParams{});
  StepperInputs in;
  in.enabled = true;
  in.load_inertia_kg_m2 = 3.4e-5;
  // 800 microsteps = 100 full steps = half a revolution, fed 1 microstep per ms.
  for (int k = 1; k <= 800; ++k) {
    in.commanded_microsteps = k;
    run(m, 1e-3, in);
  }
  const auto& s = run(m, 0.3, in);
  CHECK(s.angle_rad == Approx(kPi).margin(kFullStepRad / 8.0 * 0.1));
  CHECK(s.lost_steps == 0);
}

TEST_CASE("a static load below holding torque gives load angle asin(T/T_hold)", "[stepper]") {
  Stepper m(StepperParams{});
  StepperInputs in;
  in.enabled = true;
  in.load_torque_n_m = 0.6;  // half the holding torque -> 30 deg electrical
  const auto& s = run(m, 0.5, in);
  CHECK(s.load_angle_el_rad == Approx(kPi / 6.0).margin(0.002));
  // electrical -> mechanical: / 50 teeth
  CHECK(s.angle_rad == Approx(-kPi / 6.0 / 50.0).margin(1e-4));
  CHECK(s.lost_steps == 0);
}

TEST_CASE("a load above holding torque slips in units of 4 full steps", "[stepper]") {
  Stepper m(StepperParams{});
  StepperInputs in;
  in.enabled = true;
  in.load_torque_n_m = 1.3;
  in.load_inertia_kg_m2 = 3.4e-5;
  const auto& s = run(m, 0.05, in);
  CHECK(s.lost_steps > 0);
  CHECK(s.lost_steps % 4 == 0);
  // the rotor really is that far behind the field (within the +-2 full steps of a stable point)
  CHECK(-s.angle_rad / kFullStepRad == Approx(static_cast<double>(s.lost_steps)).margin(2.0));
}

TEST_CASE("driver disabled: no torque, the command is lost", "[stepper]") {
  Stepper m(StepperParams{});
  StepperInputs in;
  in.enabled = false;
  for (int k = 1; k <= 160; ++k) {  // 20 full steps
    in.commanded_microsteps = k;
    run(m, 1e-3, in);
  }
  CHECK(m.state().angle_rad == Approx(0.0).margin(1e-12));
  CHECK(m.state().motor_torque_n_m == 0.0);
  CHECK(m.state().lost_steps == 20);
}

TEST_CASE("slow drive follows 30 % of the pulses and counts the rest as lost", "[stepper]") {
  Stepper m(StepperParams{});
  m.set_pulse_fraction(0.3);
  StepperInputs in;
  in.enabled = true;
  in.load_inertia_kg_m2 = 3.4e-5;
  for (int k = 1; k <= 1600; ++k) {  // one revolution commanded
    in.commanded_microsteps = k;
    run(m, 5e-4, in);
  }
  const auto& s = run(m, 0.2, in);
  CHECK(s.angle_rad == Approx(0.3 * 2.0 * kPi).margin(kFullStepRad / 8.0));
  CHECK(s.lost_steps == 140);  // 200 - 60 full steps
}

#include "plant/sin_cos.hpp"

TEST_CASE("the stepper's inline sin and cos agree with libm's", "[stepper]") {
  double worst = 0.0;
  for (int i = -200000; i <= 200000; ++i) {
    const double x = i * (3.2 / 200000.0);  // the load angle's range, (-pi, pi], and a little past it
    const auto sc = rowfeed::plant::detail::sin_cos(x);
    worst = std::max({worst, std::abs(sc.sin - std::sin(x)), std::abs(sc.cos - std::cos(x))});
  }
  CHECK(worst <= 1e-15);
  for (double x : {0.0, 1e-300, -1e-8, 100.0, -2345.6}) {
    const auto sc = rowfeed::plant::detail::sin_cos(x);
    CHECK(sc.sin == Approx(std::sin(x)).margin(1e-14));
    CHECK(sc.cos == Approx(std::cos(x)).margin(1e-14));
  }
}

TEST_CASE("the stepper's rounding without libm is nearbyint's, bit for bit", "[stepper]") {
  using rowfeed::plant::detail::nearest_whole;
  int differ = 0;
  for (int i = -400000; i <= 400000; ++i) {
    const double x = i * 0.00125;  // ties (k + 0.5) every 400 values, both signs
    if (std::signbit(nearest_whole(x)) != std::signbit(std::nearbyint(x)) || nearest_whole(x) != std::nearbyint(x))
      ++differ;
  }
  CHECK(differ == 0);
  for (double x : {0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 0.49999999999999994, -0.49999999999999994, 4503599627370495.5,
                   0x1p51 - 0.5, 0x1p51, 1e300, -1e300, 0.0, -0.0}) {
    INFO("x = " << x);
    CHECK(nearest_whole(x) == std::nearbyint(x));
  }
  CHECK(std::isnan(nearest_whole(std::nan(""))));
  CHECK(nearest_whole(INFINITY) == INFINITY);
}
