#include <catch2/catch.hpp>

#include "common/config_error.hpp"
#include "plant/claw.hpp"

using namespace rowfeed::plant;

TEST_CASE("TIAN et al. 2023 eq. (14): H = 35 gives Z 89, beta 8.4, L 17.7", "[claw]") {
  auto s = solve_claw_for_plate_gap(28.0, 2.0, 50.0, 4.0, 35.0);
  CHECK(s.needle_length_mm == Approx(89.0));
  CHECK(s.beta_deg == Approx(8.4).margin(0.01));
  CHECK(s.hole_distance_mm == Approx(17.7).margin(0.05));
  // and back: the same beta returns H = 35
  auto b = solve_claw_for_beta(28.0, 2.0, 50.0, 4.0, s.beta_deg);
  CHECK(b.plate_gap_mm == Approx(35.0).margin(1e-9));
}

TEST_CASE("TIAN et al. 2023 Table 1: Z for beta 10..6 deg", "[claw]") {
  const double beta[] = {10, 9, 8, 7, 6};
  const double z[] = {74.86, 83.10, 93.41, 106.67, 124.37};
  for (int i = 0; i < 5; ++i) {
    auto s = solve_claw_for_beta(28.0, 2.0, 50.0, 4.0, beta[i]);
    INFO("beta " << beta[i]);
    CHECK(s.needle_length_mm == Approx(z[i]).margin(0.01));
    CHECK(s.plate_gap_mm == Approx(z[i] - 54.0).margin(0.01));
  }
}

TEST_CASE("linkage vs push-rod stroke", "[claw]") {
  ClawDesign d;
  auto closed = needle_pose(d, 50.0);
  CHECK(closed.tip_gap_mm == Approx(2.09).margin(0.01));
  CHECK(closed.beta_deg == Approx(8.37).margin(0.01));
  CHECK(closed.tip_below_plate_mm == Approx(53.05).margin(0.01));
  auto open = needle_pose(d, 0.0);
  CHECK(open.tip_gap_mm == Approx(17.24).margin(0.01));
  CHECK(open.beta_deg == Approx(3.47).margin(0.01));
  CHECK(open.tip_below_plate_mm == Approx(3.84).margin(0.01));
  // monotone in between, clamped outside
  double last_gap = 1e9, last_below = -1e9;
  for (double r = 0.0; r <= 50.0; r += 1.0) {
    auto p = needle_pose(d, r);
    CHECK(p.tip_gap_mm < last_gap);
    CHECK(p.tip_below_plate_mm > last_below);
    last_gap = p.tip_gap_mm;
    last_below = p.tip_below_plate_mm;
  }
  CHECK(needle_pose(d, 60.0).tip_gap_mm == Approx(closed.tip_gap_mm));
  CHECK(needle_pose(d, -5.0).tip_gap_mm == Approx(open.tip_gap_mm));
}

TEST_CASE("RecurDyn STEP: ends, midpoint, clamping", "[claw][hu2022]") {
  using hu2022::recurdyn_step;
  CHECK(recurdyn_step(0.0, 0.0, 0.0, 0.193, -54.0) == 0.0);
  CHECK(recurdyn_step(0.193, 0.0, 0.0, 0.193, -54.0) == -54.0);
  CHECK(recurdyn_step(0.0965, 0.0, 0.0, 0.193, -54.0) == Approx(-27.0));
  // d = 0.25: d^2 (3 - 2 d) = 0.15625
  CHECK(recurdyn_step(0.25, 0.0, 10.0, 1.0, 20.0) == Approx(11.5625));
  CHECK(recurdyn_step(-1.0, 0.0, 10.0, 1.0, 20.0) == 10.0);
  CHECK(recurdyn_step(9.0, 0.0, 10.0, 1.0, 20.0) == 20.0);
}

TEST_CASE("HU et al. 2022 Table 3 motion expressions", "[claw][hu2022]") {
  using namespace hu2022;
  CHECK(insertion_34mm(0.193, 0.296) == Approx(-54.0));
  CHECK(insertion_34mm(0.25, 0.296) == Approx(-54.0));
  CHECK(insertion_34mm(0.296 + 0.193, 0.296) == Approx(0.0).margin(1e-12));
  CHECK(insertion_34mm(0.0, 0.296) == 0.0);
  // Table 3's clamp-start times follow the mean speed: 0.096 s * 280 mm/s = 26.9 mm; the
  // cubic blend is there at d = 0.096 / 0.193: 54 d^2 (3 - 2 d) = 26.79 mm
  const double d = 0.096 / 0.193;
  CHECK(-insertion_34mm(0.096, 0.296) == Approx(54.0 * d * d * (3.0 - 2.0 * d)).epsilon(1e-12));
  CHECK(-insertion_34mm(0.096, 0.296) == Approx(0.096 * 280.0).margin(0.2));
  CHECK(clamp_displacement_mm(0.096) == 0.0);
  CHECK(clamp_displacement_mm(0.196) == Approx(25.0));
  CHECK(clamp_displacement_mm(0.296) == Approx(50.0));
  CHECK(table3(27).ramp_s == 0.168);
  CHECK(table3(36).stroke_mm == 56.0);
  CHECK_THROWS_AS(table3(40), rowfeed::ConfigError);
  // the mean insertion speed: 54 mm in 0.193 s = 280 mm/s (HU et al. 2022 I_v)
  CHECK(54.0 / 0.193 == Approx(280.0).margin(0.5));
  CHECK(finger_tip_distance_mm(0.0) == kFingerTipOpenMm);
  CHECK(finger_tip_distance_mm(50.0) == Approx(kFingerTipClosedMm));
}

TEST_CASE("HU et al. 2022 eq. (1) with Table 2", "[claw][hu2022]") {
  auto e = hu2022::evaluate_eq1(hu2022::FingerClaw{});
  // tan a = (34 - 30) / (2 * 92.5)
  CHECK(e.alpha_open_deg == Approx(1.2386).margin(1e-3));
  // tan 11 deg = 4 / (2 H2')
  CHECK(e.H2_closed_mm == Approx(10.289).margin(1e-3));
  CHECK(e.L4_closed_mm == Approx(158.5 - 2.0 / 0.190809).margin(1e-3));
  CHECK(e.D_open_mm == Approx(158.5 * 0.999766 - 92.5 + 25.5).margin(1e-2));
}
