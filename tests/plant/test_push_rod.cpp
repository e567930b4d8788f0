#include <catch2/catch.hpp>

#include <cmath>

#include "plant/push_rod.hpp"

using namespace rowfeed::plant;

namespace {
constexpr double kDt = 1e-4;
// time to reach `mm` while extending with the given load, s
double time_to(PushRod& rod, double mm, PushRodInputs in, double limit_s = 5.0) {
  for (int i = 1; i * kDt <= limit_s; ++i) {
    rod.set_time(i * kDt);
    if (rod.step(kDt, in).rod_mm >= mm) return i * kDt;
  }
  return -1.0;
}
}  // namespace

namespace {
// The tests pin the speed they check against; the machine's default may differ.
PushRodParams rod150() {
  PushRodParams p;
  p.no_load_speed_mm_s = 150.0;
  return p;
}
}  // namespace

TEST_CASE("full stroke takes 50/150 s plus the motor lag", "[push_rod]") {
  PushRod rod(rod150());
  PushRodInputs in;
  in.extend = true;
  const double t = time_to(rod, 50.0, in);
  // first-order spin-up loses one time constant of travel: T = stroke / v + tau
  CHECK(t == Approx(50.0 / 150.0 + 0.02).margin(0.002));
  CHECK(rod.state().at_extended_end);
  rod.step(kDt, in);
  CHECK_FALSE(rod.state().motor_on);  // the internal end switch cut it
  CHECK(rod.state().rod_mm == 50.0);
}

TEST_CASE("retract, brake, coast", "[push_rod]") {
  PushRod rod(rod150(), 50.0);
  PushRodInputs in;
  in.retract = true;
  for (int i = 0; i < 1000; ++i) rod.step(kDt, in);  // 0.1 s
  const double mm = rod.state().rod_mm;
  CHECK(rod.state().speed_mm_s == Approx(-150.0 * (1.0 - std::exp(-0.1 / 0.02))).margin(0.1));
  CHECK(mm == Approx(50.0 - 150.0 * (0.1 - 0.02)).margin(0.1));
  in.extend = true;  // both: dynamic brake, tau 4 ms -> travels ~ v * tau = 0.6 mm
  for (int i = 0; i < 500; ++i) rod.step(kDt, in);
  CHECK(rod.state().speed_mm_s == Approx(0.0).margin(1e-3));
  CHECK(mm - rod.state().rod_mm == Approx(150.0 * 0.004).margin(0.05));
  CHECK_FALSE(rod.state().motor_on);
}

TEST_CASE("load slows the rod linearly to the stall force", "[push_rod]") {
  PushRod rod(rod150());
  PushRodInputs in;
  in.extend = true;
  in.load_force_n = 250.0;  // half of 500 N stall
  for (int i = 0; i < 2000; ++i) rod.step(kDt, in);
  CHECK(rod.state().speed_mm_s == Approx(75.0).margin(0.01));
}

TEST_CASE("push rod faults", "[push_rod]") {
  PushRodInputs in;
  in.extend = true;
  SECTION("slow: x0.3") {
    PushRod rod(rod150());
    rod.set_fault({FaultKind::slow, 0.0});
    CHECK(time_to(rod, 50.0, in) == Approx(50.0 / 45.0 + 0.02).margin(0.002));
  }
  SECTION("jammed at 0.1 s") {
    PushRod rod(rod150());
    rod.set_fault({FaultKind::jammed, 0.1});
    CHECK(time_to(rod, 50.0, in, 1.0) < 0.0);
    CHECK(rod.state().rod_mm == Approx(150.0 * (0.1 - 0.02)).margin(0.3));
  }
}
