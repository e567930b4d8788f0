#include <catch2/catch.hpp>

#include <cmath>

#include "plant/spread.hpp"
#include "profile.hpp"

using namespace rowfeed::plant;

namespace {
constexpr double kDt = 1e-4;
}

TEST_CASE("spread travel per tray: (n-1) * (cup pitch - tray pitch)", "[spread]") {
  CHECK(Spread(SpreadParams{}, 8, 32.0).max_travel_mm() == Approx(371.0));  // TIAN et al. 2023 L_S
  CHECK(Spread(SpreadParams{}, 7, 37.0).max_travel_mm() == Approx(288.0));
  CHECK(Spread(SpreadParams{}, 6, 43.0).max_travel_mm() == Approx(210.0));
  Spread s(SpreadParams{}, 8, 32.0);
  REQUIRE(s.state().claw_lateral_mm.size() == 8);
  CHECK(s.state().claw_lateral_mm[7] == Approx(7 * 32.0));
}

TEST_CASE("128 cells: 371 mm spread in ~1 s to the cup pitch, then gathered again", "[spread]") {
  Spread s(SpreadParams{}, 8, 32.0);
  const double v = 371.0 / 0.75;
  test::Trapezoid open{371.0, v, v / 0.25};  // TIAN et al. 2023 §2.1: 1 s, 0.25 s ramps
  double t = 0.0;
  double open_at = -1.0;
  for (; t < 1.3; t += kDt) {
    const auto& st = s.step(kDt, {open.steps(t, s.drive().steps_per_mm()), true});
    if (open_at < 0 && st.travel_mm >= 370.0) open_at = t;
  }
  const auto& st = s.state();
  CHECK(open_at == Approx(1.0).margin(0.05));
  CHECK(st.drive.lost_steps == 0);
  CHECK(st.pitch_mm == Approx(85.0).margin(0.2));
  for (int i = 0; i < 8; ++i) CHECK(st.claw_lateral_mm[static_cast<std::size_t>(i)] == Approx(i * st.pitch_mm));
  CHECK(st.claw_lateral_mm[7] == Approx(7 * 85.0).margin(1.0));
  test::Trapezoid close{-371.0, v, v / 0.25, t, 371.0};
  for (; t < 2.6; t += kDt) s.step(kDt, {close.steps(t, s.drive().steps_per_mm()), true});
  CHECK(s.state().travel_mm == Approx(0.0).margin(0.5));
  CHECK(s.state().pitch_mm == Approx(32.0).margin(0.1));
  CHECK(s.state().drive.lost_steps == 0);
}

TEST_CASE("over-commanded spread stops at the limit bolts and loses steps", "[spread]") {
  Spread s(SpreadParams{}, 6, 43.0);  // 210 mm of travel
  test::Trapezoid mv{260.0, 300.0, 1500.0};
  for (double t = 0.0; t < 1.5; t += kDt) s.step(kDt, {mv.steps(t, s.drive().steps_per_mm()), true});
  CHECK(s.state().travel_mm <= 210.0);
  CHECK(s.state().pitch_mm <= 85.0);
  CHECK(s.state().travel_mm >= 210.0 - 2 * 0.715);  // rests on a stable point near the bolts
  // 50 mm beyond the bolts = 70 full steps, lost in slips of 4
  CHECK(s.state().drive.lost_steps == Approx(70.0).margin(3.0));
}
