// The cycle test end to end: the feeder program on the simulated machine, every seedling
// scored by the plant. Targets from HU et al. 2022 Table 7 (72-cell cucumber, 2 trays per rate):
// S = 99.28 / 97.86 / 96.45 % at 16 / 20 / 24 picks per minute.
#include <catch2/catch.hpp>

#include <fstream>

#include "rig/cycle_test.hpp"
#include "line.hpp"

using namespace rowfeed;

namespace {
rig::RateResult run(double rate, std::uint64_t seed = 1, int cells = 72) {
  rig::CycleTestOptions o;
  o.tray_cells = cells;
  o.trays = 2;
  o.seed = seed;
  return rig::run_cycle_test(rowfeed::test::config(), o, rate);
}
}  // namespace

TEST_CASE("72-cell, 2 trays, seed 1: the trial's pattern", "[cycletest]") {
  const auto r16 = run(16), r20 = run(20), r24 = run(24);
  for (const auto* r : {&r16, &r20, &r24}) {
    INFO("rate " << r->rate_per_min);
    CHECK_FALSE(r->alarm);
    CHECK(r->cells == 144);
    CHECK(r->rows == 24);
    // HU et al. 2022: 138-141 of 144 cells held a seedling; ours are drawn at 3 % empty.
    CHECK(r->seedlings >= 134);
    CHECK(r->seedlings <= 144);
    CHECK(r->success_pct >= 96.0);
    CHECK(r->broken < 0.01 * r->seedlings);
    CHECK(r->pick_failures + r->broken + r->drop_failures + r->seedlings * r->success_pct / 100.0 ==
          Approx(r->seedlings));
    // The mechanics keep the pace: at most the tray-change row starts late.
    CHECK(r->achieved_rate_per_min == Approx(r->rate_per_min).epsilon(0.01));
  }
  CHECK(r24.drop_failures >= r16.drop_failures);
  CHECK(r24.drop_failures > 0);
}

TEST_CASE("over seeds, success falls and drop failures rise with the rate", "[cycletest]") {
  double s16 = 0, s24 = 0;
  int d16 = 0, d24 = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const auto a = run(16, seed), b = run(24, seed);
    s16 += a.success_pct;
    s24 += b.success_pct;
    d16 += a.drop_failures;
    d24 += b.drop_failures;
  }
  CHECK(s16 > s24);
  CHECK(d24 > d16);
  CHECK(s24 / 6 >= 96.0);
}

TEST_CASE("same seed, same trace: the run is bit-identical", "[cycletest][determinism]") {
  const auto a = run(24, 3), b = run(24, 3);
  REQUIRE(a.cells_detail.size() == b.cells_detail.size());
  for (std::size_t i = 0; i < a.cells_detail.size(); ++i) {
    CHECK(a.cells_detail[i].fate == b.cells_detail[i].fate);
    CHECK(a.cells_detail[i].landing_error_mm == b.cells_detail[i].landing_error_mm);
    CHECK(a.cells_detail[i].pick.grip_force_n == b.cells_detail[i].pick.grip_force_n);
  }
  CHECK(a.sim_s == b.sim_s);
  CHECK(a.substeps == b.substeps);
  const auto c = run(24, 4);
  bool differs = false;
  for (std::size_t i = 0; i < std::min(a.cells_detail.size(), c.cells_detail.size()); ++i)
    differs = differs || a.cells_detail[i].landing_error_mm != c.cells_detail[i].landing_error_mm;
  CHECK(differs);
}

TEST_CASE("105 and 128 cells with their recipes", "[cycletest]") {
  for (int cells : {105, 128}) {
    const auto r = run(24, 1, cells);
    INFO(cells << " cells");
    CHECK_FALSE(r.alarm);
    CHECK(r.cells == 2 * cells);
    CHECK(r.success_pct >= 96.0);
  }
}

TEST_CASE("a rate the mechanics cannot keep runs late and names the bottleneck", "[cycletest]") {
  const auto r = run(40);
  CHECK_FALSE(r.alarm);
  CHECK(r.late_cycles > 0);
  CHECK(r.achieved_rate_per_min < 38.0);
  CHECK(r.achieved_rate_per_min > 20.0);
  CHECK_FALSE(r.limited_by.empty());
}

namespace {
// The analytic pick, but the plug comes off the opened needles late, or not at all: what the
// DEM's drop phase hands to the drop model.
struct LateRelease : plant::PlugModel {
  plant::AnalyticPlugModel inner;
  double delay_s = 0.0;
  bool stuck = false;
  std::string name() const override { return "late-release"; }
  plant::PickOutcome pick(const plant::PickConditions& c, const plant::Seedling& s) override {
    plant::PickOutcome o = inner.pick(c, s);
    o.release_delay_s = delay_s;
    o.stuck_on_needles = stuck;
    return o;
  }
};

plant::Score one_tray(plant::PlugModel* model) {
  rowfeed::test::Line l(1, {}, 24.0, 1, 1, model);
  l.program.start();
  l.run_until([&] { return l.program.counters().rows == 12; }, 60.0);
  l.run_until([] { return false; }, 3.0);  // the last row's drop
  return l.handling().score();
}
}  // namespace

TEST_CASE("the drop model takes the plug model's release: stuck plugs all miss the cup", "[cycletest]") {
  const plant::Score base = one_tray(nullptr);
  REQUIRE(base.seedlings >= 65);
  REQUIRE(base.success >= base.seedlings - 4);  // seed 1 at 24/min: a near-clean tray
  LateRelease same;  // zero delay, not stuck: the analytic outcome unchanged
  const plant::Score s0 = one_tray(&same);
  CHECK(s0.success == base.success);
  CHECK(s0.missed_cup == base.missed_cup);
  LateRelease glued;
  glued.stuck = true;
  const plant::Score s1 = one_tray(&glued);
  CHECK(s1.success == 0);
  CHECK(s1.missed_cup == base.success + base.missed_cup);
}

TEST_CASE("DEM parameters for the cycle test (--dem-params): refused for another plug model, bad keys named", "[cycletest]") {
  auto with_params = [](const std::string& file) {
    plant::PlugModelSource s = rowfeed::test::config().plug_source;
    s.params_file = file;
    return s;
  };
  REQUIRE_THROWS_WITH(rig::plug_models().make("analytic", with_params("any.json")),
                      Catch::Contains("plug model analytic takes no parameter file"));
  const std::string f = ROWFEED_BINARY_DIR "/test_dem_params_bad.json";
  {
    std::ofstream o(f);
    o << R"({"inertia_scale": 4, "intertia": 2})";
  }
  REQUIRE_THROWS_WITH(rig::plug_models().make("dem", with_params(f)), Catch::Contains("intertia"));
  {
    std::ofstream o(f);
    o << R"({"inertia_scale": 4})";
  }
  CHECK(rig::plug_models().make("dem", with_params(f))->name() == "dem");
}
