// Issue #19: parameter studies. The statistics on TIAN 2023's own numbers, the L9 array, the
// parameter table's refusals, and shards merged byte for byte into the unsharded result.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/config_error.hpp"
#include "support/cli.hpp"
#include "support/config.hpp"
#include "tools/reports/doe.hpp"
#include "tools/reports/sweep.hpp"

using namespace rowfeed::tools;
using Catch::Matchers::WithinAbs;
using rowfeed::ConfigError;
using rowfeed::test::run_rowfeed;
using rowfeed::test::slurp;
using rowfeed::test::temp_dir;

namespace {

// TIAN 2023 Table 3's response, from its counts of seedlings fed (115 of 144, ...): the
// printed η is rounded to 0.01, the paper's Tables 4 and 5 were computed before rounding.
std::vector<double> tian_response() {
  std::vector<double> y;
  for (int k = 0; k < 9; ++k) y.push_back(100.0 * sweep::kTian2023Table3Fed[k] / sweep::kTian2023Table3Cells[k]);
  return y;
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST_CASE("TIAN 2023 Table 3's counts give its Table 4 range analysis") {
  const auto y = tian_response();
  for (int k = 0; k < 9; ++k) CHECK_THAT(y[k], WithinAbs(sweep::kTian2023Table3[k], 0.005));  // its printed η
  const auto rows = doe::range_analysis(doe::l9(), {3, 3, 3, 3}, y);
  REQUIRE(rows.size() == 4);
  for (int f = 0; f < 4; ++f) {
    for (int i = 0; i < 3; ++i) {
      if (f == 2 && i == 2) continue;  // C's K3: misprinted, below
      CHECK_THAT(rows[f].k_sum[i], WithinAbs(sweep::kTian2023Table4K[f][i], 0.006));
    }
    CHECK_THAT(rows[f].range, WithinAbs(sweep::kTian2023Table4R[f], 0.006));
    CHECK(rows[f].runs == std::vector<int>{3, 3, 3});
  }
  // Table 4 prints C's K3 as 263.78, B's K3 again; runs 2, 4, 9 (C at level 3) sum to 263.96.
  CHECK_THAT(rows[2].k_sum[2], WithinAbs(89.583 + 90.0 + 84.375, 0.001));
  CHECK_THAT(rows[2].k_sum[2], WithinAbs(263.96, 0.005));
  // Factor order D > A > C > B and the optimum A3 B2 C2 D2.
  CHECK(doe::factor_order(rows) == std::vector<int>{3, 0, 2, 1});
  CHECK(rows[0].best_level == 2);
  CHECK(rows[1].best_level == 1);
  CHECK(rows[2].best_level == 1);
  CHECK(rows[3].best_level == 1);
  CHECK_THAT(rows[3].k_mean[1], WithinAbs(274.85 / 3, 0.003));
}

TEST_CASE("TIAN 2023 Table 3's counts give its Table 5 ANOVA, with B pooled as the error") {
  const auto a = doe::anova(doe::l9(), {3, 3, 3, 3}, tian_response());
  // Four 3-level factors in nine runs leave no residual: the smallest SS (B) is the error.
  CHECK_FALSE(a.residual_error);
  CHECK(a.factors[1].pooled_into_error);
  CHECK(a.df_error == 2);
  CHECK(a.df_total == 8);
  for (int f = 0; f < 4; ++f) {
    CHECK(a.factors[f].df == 2);
    CHECK_THAT(a.factors[f].ss, WithinAbs(sweep::kTian2023Table5SS[f], 0.005));
    // Table 5's MS are cut, not rounded, to 0.01 (A: 25.055 / 2 = 12.5275 printed 12.52).
    CHECK_THAT(a.factors[f].ms, WithinAbs(sweep::kTian2023Table5MS[f], 0.01));
  }
  CHECK_THAT(a.ss_error, WithinAbs(0.24, 0.005));
  CHECK_FALSE(a.factors[1].f);
  CHECK_THAT(*a.factors[0].f, WithinAbs(106.40, 0.01));
  CHECK_THAT(*a.factors[2].f, WithinAbs(2.57, 0.005));
  CHECK_THAT(*a.factors[3].f, WithinAbs(555.56, 0.01));
  // Its "total" 156.74 is the sum of its rounded SS; the exact total is 156.72.
  CHECK_THAT(a.ss_total, WithinAbs(156.72, 0.005));
  CHECK_THAT(a.factors[0].ss + a.factors[1].ss + a.factors[2].ss + a.factors[3].ss, WithinAbs(a.ss_total, 1e-9));
  // ** at 0.01 for A and D (F(2, 2) at 0.01 is 99), C not significant.
  CHECK(doe::significance(a.factors[0].p) == "**");
  CHECK(doe::significance(a.factors[3].p) == "**");
  CHECK(doe::significance(a.factors[2].p) == "");
  // P(F(2,2) > f) = 1 / (1 + f) exactly.
  CHECK_THAT(*a.factors[0].p, WithinAbs(1.0 / (1.0 + *a.factors[0].f), 1e-12));
}

TEST_CASE("The printed (rounded) Table 3 gives Tables 4 and 5 to their last digit") {
  const std::vector<double> y(std::begin(sweep::kTian2023Table3), std::end(sweep::kTian2023Table3));
  const auto a = doe::anova(doe::l9(), {3, 3, 3, 3}, y);
  CHECK_THAT(*a.factors[0].f, WithinAbs(106.40, 0.5));  // 106.24
  CHECK_THAT(*a.factors[3].f, WithinAbs(555.56, 3.0));  // 553.31
  CHECK(a.factors[1].pooled_into_error);
}

TEST_CASE("incomplete beta, F and t against closed forms and tables") {
  CHECK_THAT(doe::incomplete_beta(2, 3, 0.5), WithinAbs(0.6875, 1e-12));     // 11/16
  CHECK_THAT(doe::incomplete_beta(1, 1, 0.3), WithinAbs(0.3, 1e-12));
  CHECK_THAT(doe::incomplete_beta(0.5, 0.5, 0.25), WithinAbs(1.0 / 3.0, 1e-10));  // (2/π) asin(√x)
  CHECK_THAT(doe::incomplete_beta(30, 40, 0.4) + doe::incomplete_beta(40, 30, 0.6), WithinAbs(1.0, 1e-12));
  CHECK_THAT(doe::f_survival(99.0, 2, 2), WithinAbs(0.01, 1e-12));
  CHECK_THAT(doe::f_survival(4.0, 2, 2), WithinAbs(0.2, 1e-12));
  CHECK_THAT(doe::f_survival(3.354, 2, 27), WithinAbs(0.05, 2e-4));  // F table: F(2, 27; 0.05) = 3.354
  CHECK_THAT(doe::t_critical(0.05, 2), WithinAbs(4.302653, 1e-5));
  CHECK_THAT(doe::t_critical(0.05, 10), WithinAbs(2.228139, 1e-5));
  CHECK_THAT(doe::t_critical(0.05, 1e6), WithinAbs(1.959966, 1e-4));
  const auto m = doe::mean_ci95({1, 2, 3});
  CHECK_THAT(m.mean, WithinAbs(2.0, 1e-12));
  CHECK_THAT(*m.half_width, WithinAbs(4.302653 / std::sqrt(3.0), 1e-5));
  CHECK_FALSE(doe::mean_ci95({5}).half_width);
}

TEST_CASE("The L9 array is orthogonal, a damaged copy and a non-array are not") {
  CHECK(doe::is_orthogonal(doe::l9(), 3));
  CHECK(doe::l9().size() == 9);
  auto broken = doe::l9();
  std::swap(broken[0][3], broken[1][3]);
  CHECK_FALSE(doe::is_orthogonal(broken, 3));
  CHECK(doe::is_orthogonal(doe::full_factorial({3, 3}), 3));
  CHECK(doe::full_factorial({2, 3, 2}).size() == 12);
  CHECK_FALSE(doe::is_orthogonal({{0, 0}, {1, 1}, {2, 2}}, 3));
}

TEST_CASE("A full factorial's ANOVA takes the residual as its error") {
  // y = 10 + 2·a + noise pattern that is pure interaction: factor b has no effect.
  const auto t = doe::full_factorial({3, 3});
  std::vector<double> y;
  for (const auto& r : t) y.push_back(10 + 2 * r[0] + ((r[0] + r[1]) % 3 == 0 ? 0.3 : -0.15));
  const auto a = doe::anova(t, {3, 3}, y);
  CHECK(a.residual_error);
  CHECK(a.df_error == 4);
  CHECK_THAT(a.factors[0].ss, WithinAbs(3 * (4.0 + 0 + 4.0), 1e-9));  // levels 10, 12, 14 around 12
  CHECK_THAT(a.factors[1].ss, WithinAbs(0.0, 1e-9));
  CHECK(doe::significance(a.factors[0].p) == "**");
}

TEST_CASE("An ANOVA of runs that do not differ has no F, not an infinite one") {
  const auto a = doe::anova(doe::full_factorial({3, 3}), {3, 3}, std::vector<double>(9, 97.14285714285714));
  CHECK(a.factors[0].ss == 0.0);
  CHECK(a.ss_error == 0.0);
  CHECK_FALSE(a.factors[0].f);
  CHECK(doe::significance(a.factors[0].p) == "");
}

TEST_CASE("sweep parameters: unknown names, values out of range, duplicates refused with the name") {
  CHECK_THROWS_WITH(sweep::parse_factor("recipe.insertion_dept_mm=36,38"),
                    Catch::Contains("unknown parameter 'recipe.insertion_dept_mm'") &&
                        Catch::Contains("did you mean 'recipe.insertion_depth_mm'"));
  CHECK_THROWS_WITH(sweep::parse_factor("seedlings.moisture_mean_pct=30,95"),
                    Catch::Contains("seedlings.moisture_mean_pct: 95 not in [5, 90] %"));
  CHECK_THROWS_WITH(sweep::parse_factor("tray.cells=72,100"), Catch::Contains("not one of 72, 105, 128"));
  CHECK_THROWS_WITH(sweep::parse_factor("tray.cells=72,,105"), Catch::Contains("level '' is not a number"));
  CHECK_THROWS_WITH(sweep::parse_factor("recipe.insertion_depth_mm=36,36"), Catch::Contains("given twice"));
  CHECK_THROWS_WITH(sweep::parse_factor("recipe.insertion_depth_mm=uniform:40:36"), Catch::Contains("LO must be below HI"));
  CHECK_THROWS_WITH(sweep::parse_factor("recipe.insertion_depth_mm=nan"), Catch::Contains("not a finite number"));
  CHECK_THROWS_WITH(sweep::parse_factor("recipe.insertion_depth_mm=0x24"), Catch::Contains("level '0x24' is not a number"));
  CHECK_THROWS_WITH(sweep::parse_factor("=1"), Catch::Contains("expected NAME=VALUES"));
  sweep::DesignRequest r;
  r.kind = sweep::Kind::factorial;
  CHECK_THROWS_WITH(sweep::make_design(r), Catch::Contains("names no factor"));
  r.factors = {sweep::parse_factor("recipe.insertion_depth_mm=36,38"), sweep::parse_factor("recipe.insertion_depth_mm=40")};
  CHECK_THROWS_WITH(sweep::make_design(r), Catch::Contains("recipe.insertion_depth_mm: given twice"));
  r.kind = sweep::Kind::l9;
  r.factors = {sweep::parse_factor("recipe.insertion_depth_mm=36,38")};
  CHECK_THROWS_WITH(sweep::make_design(r), Catch::Contains("needs 3 levels"));
  r.kind = sweep::Kind::montecarlo;
  r.factors = {sweep::parse_factor("recipe.insertion_depth_mm=uniform:36:40")};
  CHECK_THROWS_WITH(sweep::make_design(r), Catch::Contains("--runs"));
  for (const char* bad : {"0/4", "5/4", "a/b", "1/0", "1", "/4", "2/", "-1/4", "1/4/2"})
    CHECK_THROWS_AS(sweep::parse_shard(bad), ConfigError);
  CHECK(sweep::parse_shard("4/4") == std::pair<int, int>{4, 4});
}

TEST_CASE("sweep designs: L9 points are TIAN 2023's, seeds and Monte-Carlo draws are fixed by the base seed") {
  sweep::DesignRequest r;
  r.kind = sweep::Kind::l9;
  r.seeds = 2;
  r.base_seed = 7;
  const auto d = sweep::make_design(r);
  REQUIRE(d.points() == 9);
  CHECK(d.runs() == 18);
  CHECK(*d.values[1][0] == 72);   // run 2: A1 B2 C3 D2
  CHECK(*d.values[1][1] == 40);
  CHECK(*d.values[1][2] == 60);
  CHECK(*d.values[1][3] == 38);
  CHECK(d.seed_of(0) == 7);
  CHECK(d.seed_of(3) == 8);
  CHECK(sweep::design_from_identity(d.identity()).digest() == d.digest());
  sweep::DesignRequest m;
  m.kind = sweep::Kind::montecarlo;
  m.mc_runs = 50;
  m.factors = {sweep::parse_factor("seedlings.moisture_mean_pct=uniform:30:50")};
  const auto a = sweep::make_design(m), b = sweep::make_design(m);
  CHECK(a.values == b.values);
  for (const auto& v : a.values) CHECK((*v[0] >= 30 && *v[0] < 50));
  m.base_seed = 2;
  CHECK(sweep::make_design(m).values != a.values);
  // Shards cover every run once.
  int covered = 0;
  for (int s = 1; s <= 4; ++s) {
    const auto [lo, hi] = sweep::shard_runs(d, s, 4);
    CHECK(lo == covered);
    covered = hi;
  }
  CHECK(covered == d.runs());
}

TEST_CASE("sweep: a depth the push rod cannot reach is refused before any run") {
  sweep::DesignRequest r;
  r.factors = {sweep::parse_factor("recipe.clamp_start_mm=-15,-20")};
  r.fixed = {sweep::parse_setting("recipe.insertion_depth_mm=34")};
  const auto d = sweep::make_design(r);
  // 72-cell recipe: depth 34, clamp start -15 (stroke 49); clamp -20 needs 54 mm.
  CHECK_THROWS_WITH(sweep::check_design(rowfeed::test::config(), d),
                    Catch::Contains("point 2") && Catch::Contains("54 mm of stroke"));
}

TEST_CASE("sweep report: a run that stopped on an alarm is counted and leaves the analysis out") {
  sweep::DesignRequest r;
  r.factors = {sweep::parse_factor("recipe.insertion_depth_mm=36,38")};
  const auto d = sweep::make_design(r);
  std::vector<sweep::RunRecord> runs(2);
  for (int k = 0; k < 2; ++k) {
    runs[k].run = runs[k].point = k;
    runs[k].result.seedlings = 140;
    runs[k].result.success_pct = 100;
  }
  runs[1].result.alarm = "TRAY_MISSING: no tray";
  const auto rep = sweep::make_report(d, runs);
  CHECK(rep.alarmed == 1);
  CHECK_FALSE(rep.ranges);
  CHECK_FALSE(rep.anova);
  CHECK(rep.points[1].completed == 0);
  CHECK(rep.effects[0][1].runs == 0);
  CHECK_THAT(sweep::format_report(rep), Catch::Contains("analysis left out: 1 of 2 runs"));
  CHECK(sweep::to_json(rep).at("alarmed_runs") == 1);
}

TEST_CASE("rowfeed sweep: shards merged byte for byte into the unsharded JSON, jobs change nothing") {
  const auto dir = temp_dir("sweep_shards");
  const std::string design = "sweep --design single --factor recipe.insertion_depth_mm=34,38 "
                             "--factor seedlings.moisture_mean_pct=30,50 --trays 1 --seeds 2 --no-progress";
  std::string out;
  REQUIRE(run_rowfeed(design + " --json " + (dir / "whole.json").string() + " --csv " + (dir / "whole.csv").string() +
                      " --svg-dir " + dir.string(), &out) == 0);
  CHECK_THAT(out, Catch::Contains("one factor at a time"));
  REQUIRE(run_rowfeed(design + " --jobs 2 --json " + (dir / "jobs2.json").string(), &out) == 0);
  const std::string whole = slurp(dir / "whole.json");
  CHECK(slurp(dir / "jobs2.json") == whole);
  const auto j = nlohmann::json::parse(whole);
  CHECK(j.at("runs").size() == 8);
  CHECK(j.at("points").size() == 4);
  CHECK(lines(slurp(dir / "whole.csv")) == 9);
  CHECK(std::filesystem::exists(dir / "main-effect-recipe.insertion_depth_mm.svg"));

  const std::string parts = (dir / "parts").string();
  std::filesystem::create_directories(parts);
  for (int s = 1; s <= 3; ++s)
    REQUIRE(run_rowfeed(design + " --shard " + std::to_string(s) + "/3 --parts-dir " + parts, &out) == 0);
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(parts)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() == 3);
  const std::string merged = (dir / "merged.json").string();
  REQUIRE(run_rowfeed("merge " + files[2] + " " + files[0] + " " + files[1] + " --json " + merged, &out, false) == 0);
  CHECK(slurp(merged) == whole);

  // A finished shard is skipped on a re-run.
  REQUIRE(run_rowfeed(design + " --shard 2/3 --parts-dir " + parts, &out) == 0);
  CHECK_THAT(out, Catch::Contains("already complete"));
  // A half-written part is refused by merge and redone by the shard.
  const std::string good = slurp(files[1]);
  { std::ofstream(files[1], std::ios::binary) << good.substr(0, good.size() / 2); }
  CHECK(run_rowfeed("merge " + files[0] + " " + files[1] + " " + files[2] + " --json " + merged, &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("not a complete part file"));
  CHECK(lines(out) == 1);
  REQUIRE(run_rowfeed(design + " --shard 2/3 --parts-dir " + parts, &out) == 0);
  CHECK_THAT(out, Catch::Contains("is not complete"));
  CHECK(slurp(files[1]) == good);
  // Missing and duplicate shards, and parts of another design.
  CHECK(run_rowfeed("merge " + files[0] + " " + files[1] + " --json " + merged, &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("shard 3 of 3 missing"));
  CHECK(run_rowfeed("merge " + files[0] + " " + files[1] + " " + files[1] + " " + files[2], &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("given twice"));
  REQUIRE(run_rowfeed(design + " --seed 5 --shard 1/3 --parts-dir " + dir.string(), &out) == 0);
  std::string other;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().rfind("sweep-", 0) == 0) other = e.path().string();
  CHECK(run_rowfeed("merge " + other + " " + files[1] + " " + files[2], &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("parts of different designs"));
  CHECK(lines(out) == 1);
  std::filesystem::remove_all(dir);
}

TEST_CASE("rowfeed sweep: bad input is one line and exit 2, an unwritable output exit 4") {
  std::string out;
  for (const std::string& args :
       {std::string("sweep --shard 0/4"), std::string("sweep --shard 5/4"), std::string("sweep --shard a/b"),
        std::string("sweep --factor nope=1,2"), std::string("sweep --factor recipe.insertion_depth_mm="),
        std::string("sweep --factor recipe.insertion_depth_mm=36 --factor recipe.insertion_depth_mm=38"),
        std::string("sweep --design L10"), std::string("sweep --seeds 0"), std::string("sweep --jobs 0"),
        std::string("sweep --design montecarlo --factor recipe.insertion_depth_mm=uniform:36:40"),
        std::string("sweep --runs 5"), std::string("sweep --shard 1/2 --json x.json"),
        std::string("merge /nonexistent/part.json")}) {
    INFO(args << " -> " << out);
    const bool sweep = args.rfind("sweep", 0) == 0;
    CHECK(run_rowfeed(args + (sweep ? " --no-progress" : ""), &out, sweep) == 2);
    CHECK(lines(out) == 1);
  }
  CHECK(run_rowfeed("merge", &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("parts is required"));
  CHECK(run_rowfeed("sweep --factor recipe.insertion_depth_mm=36 --trays 1 --no-progress --json /nonexistent/x.json", &out) == 4);
  CHECK(lines(out) == 1);
}

// HU 2022's study as a design of DEM picks: its five conditions, and the parameters a pick
// does not have refused rather than ignored.
TEST_CASE("sweep pick study: hu2022 is HU 2022's five conditions, parameters outside the study refused") {
  sweep::DesignRequest r;
  r.kind = sweep::Kind::hu2022;
  r.study = sweep::Study::dem_pick;
  r.plug = "dem";
  r.response = "force_p90_n";
  r.seeds = 6;
  const auto d = sweep::make_design(r);
  REQUIRE(d.points() == 6);
  CHECK(d.runs() == 36);
  const rowfeed::rig::ConfigFolder& config = rowfeed::test::config();
  // Depth 32/34/36 at clamp 4; clamp 2/4/6 at depth 34 (the base values of a pick).
  const std::vector<std::pair<double, double>> hu = {{32, 4}, {34, 4}, {36, 4}, {34, 2}, {34, 4}, {34, 6}};
  for (int p = 0; p < 6; ++p) {
    const auto s = sweep::setup_for(config, d, p);
    CHECK(s.pick.depth_mm == hu[static_cast<std::size_t>(p)].first);
    CHECK(s.pick.clamp_start_mm == hu[static_cast<std::size_t>(p)].second);
    CHECK(s.pick.speed_mm_s == 280.0);
  }
  CHECK(sweep::design_from_identity(d.identity()).digest() == d.digest());

  auto refused = [](sweep::DesignRequest q, const std::string& what) {
    CHECK_THROWS_WITH(sweep::make_design(q), Catch::Contains(what));
  };
  sweep::DesignRequest q = r;
  q.kind = sweep::Kind::factorial;
  q.factors = {sweep::parse_factor("recipe.insertion_depth_mm=34,36")};
  refused(q, "not a parameter of a DEM pick");
  q.factors = {sweep::parse_factor("pick.depth_mm=34,36")};
  q.response = "success";
  refused(q, "not a response of the pick study");
  q.response = "mass_lost_pct";
  q.plug = "analytic";
  refused(q, "--plug dem");
  sweep::DesignRequest c;  // a cycle test
  c.factors = {sweep::parse_factor("pick.depth_mm=34,36")};
  refused(c, "a parameter of the pick study");
  c.factors = {sweep::parse_factor("dem.wall_pull_off_n=0.1,0.2")};
  refused(c, "a parameter of the DEM plug, not of --plug analytic");
  c.plug = "dem";
  // The cycle test's DEM plug gets them as its inline parameters (over --dem-params' file).
  const auto cd = sweep::make_design(c);
  CHECK(sweep::setup_for(config, cd, 1).config.plug_source.params.at("wall_pull_off_n").get<double>() == 0.2);
  c.factors = {sweep::parse_factor("dem.cohesion_j_m3=1e4,2e4")};
  CHECK(sweep::setup_for(config, sweep::make_design(c), 0).config.plug_source.params.at("particle_particle")
            .at("cohesion_j_m3").get<double>() == 1e4);
  // ... and its reader checks them (target_particles must be 10 or more).
  rowfeed::plant::PlugModelSource src;
  src.params = {{"target_particles", 5}};
  CHECK_THROWS_WITH(rowfeed::rig::plug_models().make("dem", src), Catch::Contains("target_particles"));
  CHECK_THROWS_WITH(rowfeed::rig::plug_models().make("analytic", src), Catch::Contains("takes no parameters"));
  CHECK_THROWS_WITH(sweep::parse_factor("dem.target_particles=150.5,200"), Catch::Contains("not a whole number"));
  // A clamp start below the depth is a path hu2022_path cannot make: refused before a run.
  sweep::DesignRequest bad = r;
  bad.kind = sweep::Kind::factorial;
  bad.factors = {sweep::parse_factor("pick.clamp_start_mm=4,20"), sweep::parse_factor("pick.depth_mm=10")};
  CHECK_THROWS_WITH(sweep::check_design(config, sweep::make_design(bad)), Catch::Contains("point 2"));
}

// Each run of a pick study is the pick `rowfeed dem` makes with the same depth, clamp start,
// seed and parameters: the figures are compared with that command's JSON, and the analysis is
// checked against the runs it is made of.
TEST_CASE("rowfeed sweep --study pick: every run is `rowfeed dem`'s pick, the analysis is of its runs") {
  const auto dir = temp_dir("sweep_picks");
  // A coarse plug (150 particles) keeps a pick under a second; the arithmetic is the same.
  const std::string design = "sweep --study pick --design factorial --factor pick.depth_mm=30,36 "
                             "--set pick.clamp_start_mm=4 --set dem.target_particles=150 --seeds 2 --seed 3 "
                             "--response mass_lost_pct --no-progress";
  std::string out;
  REQUIRE(run_rowfeed(design + " --json " + (dir / "picks.json").string() + " --csv " + (dir / "picks.csv").string(),
                      &out) == 0);
  CHECK_THAT(out, Catch::Contains("one DEM pick a run") && Catch::Contains("response mass_lost_pct (%), lower is better"));
  REQUIRE(run_rowfeed(design + " --jobs 2 --json " + (dir / "jobs2.json").string(), &out) == 0);
  const std::string whole = slurp(dir / "picks.json");
  CHECK(slurp(dir / "jobs2.json") == whole);
  const auto j = nlohmann::json::parse(whole);
  REQUIRE(j.at("runs").size() == 4);
  CHECK(lines(slurp(dir / "picks.csv")) == 5);
  { std::ofstream(dir / "p.json") << R"({"target_particles": 150})"; }
  std::vector<double> y;
  for (const auto& run : j.at("runs")) {
    const double depth = run.at("point") == 0 ? 30 : 36;
    const std::string one = (dir / "one.json").string();
    REQUIRE(run_rowfeed("dem --depth " + std::to_string(depth) + " --clamp-start 4 --seed " +
                            std::to_string(run.at("seed").get<int>()) + " --params " + (dir / "p.json").string() +
                            " --json " + one, &out) == 0);
    const auto ref = nlohmann::json::parse(slurp(one));
    const auto& p = run.at("pick");
    CHECK(p.at("mass_lost_pct").get<double>() == 100.0 * ref.at("mass_lost_fraction").get<double>());
    CHECK(p.at("pull_out_n").get<double>() == ref.at("pull_out_force_n").get<double>());
    CHECK(p.at("force_p90_n").get<double>() == ref.at("force_p90_n").get<double>());
    CHECK(p.at("lifted").get<bool>() == ref.at("lifted").get<bool>());
    CHECK(p.at("broken").get<bool>() == ref.at("broken").get<bool>());
    CHECK(run.at("s2").get<int>() == (ref.at("lifted").get<bool>() && ref.at("broken").get<bool>() ? 1 : 0));
    y.push_back(p.at("mass_lost_pct").get<double>());
  }
  // Runs are point-major: (30, seed 3), (30, seed 4), (36, seed 3), (36, seed 4).
  const auto& ra = j.at("range_analysis").at(0);
  CHECK_THAT(ra.at("k").at(0).get<double>(), WithinAbs((y[0] + y[1]) / 2, 1e-9));
  CHECK_THAT(ra.at("k").at(1).get<double>(), WithinAbs((y[2] + y[3]) / 2, 1e-9));
  CHECK(ra.at("best_level").get<int>() == (y[0] + y[1] <= y[2] + y[3] ? 1 : 2));  // lower is better
  CHECK(j.at("points").at(1).at("pick").at("mass_lost_pct").at("mean").get<double>() == (y[2] + y[3]) / 2);
  // Outside the study, one line and exit 2.
  CHECK(run_rowfeed("sweep --study pick --trays 1 --no-progress", &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("--trays: a pick study"));
  CHECK(lines(out) == 1);
  CHECK(run_rowfeed("sweep --study pick --factor recipe.grip_dwell_s=1,2 --no-progress", &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("not a parameter of a DEM pick"));
  CHECK(run_rowfeed("sweep --study pick --response grip --no-progress", &out, false) == 2);
  CHECK_THAT(out, Catch::Contains("not a response"));
  std::filesystem::remove_all(dir);
}
