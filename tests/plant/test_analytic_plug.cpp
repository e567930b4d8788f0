#include <catch2/catch.hpp>

#include <cmath>

#include "plant/analytic_plug.hpp"
#include "plant/claw.hpp"
#include "plant/seedlings.hpp"
#include "plant/tray.hpp"

using namespace rowfeed::plant;

namespace {

// The needle path of TIAN et al. 2023's claw for a full push-rod stroke started with the retracted
// tips `above_mm` above the plug (the arm stopped at C), then a 20 mm lift.
PickConditions full_stroke_path(double above_mm, double stroke_mm = 49.0) {
  PickConditions c;
  const ClawDesign d;
  const double z0 = needle_pose(d, 0.0).tip_below_plate_mm;
  double t = 0.0;
  for (double r = 0.0; r <= stroke_mm + 1e-9; r += 0.5, t += 0.002) {
    const NeedlePose p = needle_pose(d, r);
    c.path.push_back({t, p.tip_below_plate_mm - z0 - above_mm, p.tip_gap_mm, p.beta_deg, 0.0});
  }
  const NeedleSample last = c.path.back();
  for (double lift = 0.5; lift <= 20.0; lift += 0.5, t += 0.002)
    c.path.push_back({t, last.tip_depth_mm, last.tip_gap_mm, last.needle_angle_deg, lift});
  c.insertion_depth_mm = last.tip_depth_mm;
  c.clamp_start_depth_mm = -above_mm;
  return c;
}

Seedling nominal() {
  Seedling s;
  s.seed = 12345;
  return s;
}

}  // namespace

TEST_CASE("TIAN et al. 2023 eq. 12: the plug's compression force", "[plant][plug][analytic]") {
  CHECK(plug_compression_force_n(7.8) == Approx(17.168).epsilon(1e-4));
  CHECK(plug_compression_force_n(0.0) == Approx(-0.7548));
  // The mean over a linear profile equals the integral divided by x (Simpson, 1000 panels).
  const double x = 10.0;
  double sum = 0.0;
  const int n = 1000;
  for (int i = 0; i <= n; ++i) {
    const double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    sum += w * plug_compression_force_n(x * i / n);
  }
  CHECK(plug_mean_compression_force_n(x) == Approx(sum * (x / n) / 3.0 / x).epsilon(1e-9));
  CHECK(plug_mean_compression_force_n(0.0) == 0.0);
}

TEST_CASE("TIAN et al. 2023 eq. 13: 7.8 mm of clamping deformation holds its 2.5 N",
          "[plant][plug][analytic]") {
  // TIAN et al. 2023 §2.2.1: S_J = 160 mm^2 at 40 mm, alpha = 8.4 deg, mu = 0.5, S_Y = 1417.5 mm^2.
  const auto fl = [](double x) { return grip_force_n(plug_compression_force_n(x), 160.0, 8.4, 0.5, 1417.5); };
  CHECK(fl(7.8) == Approx(2.483).margin(0.005));
  // Solve F_L(x) = 2.5 N by bisection: the paper's answer is 7.8 mm.
  double lo = 5.0, hi = 10.0;
  for (int i = 0; i < 60; ++i) ((fl(0.5 * (lo + hi)) < 2.5) ? lo : hi) = 0.5 * (lo + hi);
  CHECK(lo == Approx(7.8).margin(0.05));
}

TEST_CASE("HU et al. 2022 Table 1: clamping force and deformation against insertion depth",
          "[plant][plug][analytic]") {
  // The table as printed: depth mm, F_1 N (2 decimals), x mm (3 decimals).
  struct Row { double depth, f1, x; };
  const Row table[] = {{27, 26.12, 9.222}, {28, 25.18, 9.099}, {29, 24.31, 8.980}, {30, 23.51, 8.868},
                       {31, 22.74, 8.756}, {32, 22.03, 8.647}, {33, 21.37, 8.546}, {34, 20.74, 8.444},
                       {35, 20.15, 8.347}, {36, 19.59, 8.251}};
  for (const Row& r : table) {
    INFO("depth " << r.depth << " mm");
    const ClampingRequirement c = clamping_requirement(r.depth);
    CHECK(c.grip_area_mm2 == Approx(135.0 + 5.0 * (r.depth - 27.0)));
    // One unit of the printed last digit: the printed F_1 A_1 products spread over +-0.9 N mm^2,
    // more than one constant can meet to half a unit.
    CHECK(c.compression_force_n == Approx(r.f1).margin(0.01));
    // Three units: the table's own F_1-x pairs disagree with eq. (3) by up to 1.6 units, and
    // our F_1's 0.006 N from the printed one moves x by 0.8 more.
    CHECK(c.deformation_mm == Approx(r.x).margin(0.003));
    CHECK(hu2022_compression_force_n(c.deformation_mm) == Approx(c.compression_force_n).epsilon(1e-9));
  }
  // With the Table 2 angle (11 deg) the same pull-out needs 38 % less clamping force.
  ClampingRequirementParams table2;
  table2.clamp_angle_deg = 11.0;
  CHECK(clamping_requirement(34.0, table2).compression_force_n / clamping_requirement(34.0).compression_force_n ==
        Approx(0.4365 / 0.7012).epsilon(2e-3));
  CHECK_THROWS(clamping_requirement(0.0));
}

TEST_CASE("the analytic plug: grip from the needles' real convergence", "[plant][plug][analytic]") {
  AnalyticPlugModel m;
  const auto c = full_stroke_path(11.0);  // the 72-cell recipe: rod starts 11 mm above
  // Full stroke: tips 48.3 mm down and converge 17.24 -> 2.1 mm, entering at ~15.5 mm.
  CHECK(c.insertion_depth_mm == Approx(37.3).margin(0.2));
  const auto ok = m.pick(c, nominal());
  CHECK(ok.lifted);
  CHECK_FALSE(ok.broken);
  // By hand: the tips cross the surface at r ~ 11.2 mm with a 15.5 mm gap and close to 2.8 mm
  // at r = 49: x_tip = 12.7 mm, mean F = 19.2 N, S_J = 4 * 37.3 = 149 mm^2, beta 8.14 deg ->
  // eq. 13 gives 2 * 19.2 * 149 * (0.52 cos b + sin b) / 1417.5 = 2.64 N.
  CHECK(ok.grip_force_n == Approx(2.64).margin(0.08));
  CHECK(ok.pull_out_force_n == Approx(1.9).margin(0.5));

  Seedling loose = nominal();
  loose.root_binding = 0.3;  // a poorly rooted plug (HU et al. 2022: the cause of its pick failures)
  CHECK_FALSE(m.pick(c, loose).lifted);

  // Tips 3 mm from the floor tear the root mat: broken (TIAN et al. 2023: plugs damaged at 40 mm).
  const auto deep = m.pick(full_stroke_path(7.5), nominal());
  CHECK(deep.lifted);
  CHECK(deep.broken);
  CHECK(deep.mass_lost_fraction >= 0.2);

  // Rod started far above the plug: little of the convergence happens inside it.
  CHECK_FALSE(m.pick(full_stroke_path(30.0), nominal()).lifted);

  Seedling empty = nominal();
  empty.present = false;
  CHECK_FALSE(m.pick(c, empty).lifted);
}

TEST_CASE("success over depth rises then falls (the single-factor trend of TIAN et al. 2023)",
          "[plant][plug][analytic]") {
  AnalyticPlugModel m;
  const auto seedlings = draw_seedlings(tray_layout(72), SeedlingPopulation{}, 7, 0);
  auto success = [&](double above_mm) {
    const auto c = full_stroke_path(above_mm);
    int ok = 0, n = 0;
    for (const auto& s : seedlings) {
      if (!s.present) continue;
      ++n;
      const auto o = m.pick(c, s);
      ok += o.lifted && !o.broken;
    }
    return static_cast<double>(ok) / n;
  };
  const double shallow = success(22.0);  // ~26 mm deep
  const double good = success(11.0);     // ~37 mm
  const double deep = success(7.0);      // ~41 mm, 3 mm from the floor
  CHECK(good > 0.95);
  CHECK(shallow < good - 0.2);
  CHECK(deep < good - 0.2);
}

TEST_CASE("seedlings are drawn from the seed, tray by tray", "[plant][seedlings]") {
  const auto lay = tray_layout(72);
  const auto a = draw_seedlings(lay, SeedlingPopulation{}, 1, 0);
  const auto b = draw_seedlings(lay, SeedlingPopulation{}, 1, 0);
  const auto other_tray = draw_seedlings(lay, SeedlingPopulation{}, 1, 1);
  REQUIRE(a.size() == 72);
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].height_mm == b[i].height_mm);
    CHECK(a[i].seed == b[i].seed);
  }
  CHECK(a[0].seed != other_tray[0].seed);
  // Over many trays: empty cells near 3 % (HU et al. 2022: 138-141 of 144) and the means as set.
  int empty = 0, n = 0;
  double h = 0;
  for (int t = 0; t < 100; ++t)
    for (const auto& s : draw_seedlings(lay, SeedlingPopulation{}, 3, static_cast<std::uint64_t>(t))) {
      ++n;
      empty += !s.present;
      h += s.height_mm;
    }
  CHECK(static_cast<double>(empty) / n == Approx(0.03).margin(0.006));
  CHECK(h / n == Approx(50.0).margin(0.3));
}
