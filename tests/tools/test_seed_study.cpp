// `rowfeed cycletest --seeds N`: alarmed runs are kept apart and out of the pooled figures, the
// pooled figures are sums of counts over sums of seedlings with Wilson intervals, compared with
// HU et al. 2022 Table 7 by Fisher's exact test; the command exits 3 when a run alarmed; the
// rates plot of such a study draws the intervals as error bars; outputs are written whole.
#include <catch2/catch.hpp>

#include "support/cli.hpp"
#include "support/options.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "tools/reports/atomic_file.hpp"
#include "tools/cli/commands.hpp"
#include "tools/cli/make_plot.hpp"
#include "tools/reports/plot_svg.hpp"
#include "tools/reports/seed_study.hpp"

using namespace rowfeed::tools;
using Catch::Matchers::WithinAbs;
using rowfeed::test::common;
using rowfeed::test::run_rowfeed;
using rowfeed::test::slurp;
using rowfeed::test::temp_dir;

namespace {

SeedRun run_at(double rate, std::uint64_t seed, int seedlings, int s1, int s2, int s3,
               std::optional<std::string> alarm = std::nullopt) {
  SeedRun r;
  r.seed = seed;
  r.rate_per_min = rate;
  r.seedlings = seedlings;
  r.pick_failures = s1;
  r.broken = s2;
  r.drop_failures = s3;
  r.alarm = std::move(alarm);
  r.success_pct = seedlings ? 100.0 * (seedlings - s1 - s2 - s3) / seedlings : 0.0;
  return r;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

// A tray sensor that fails 15 s in: the first tray's rows are picked, then the tray looks gone
// and the machine stops on TRAY_MISSING with a part of its seedlings scored.
constexpr const char* kFault = "tray_present:stuck_off@15";

}  // namespace

TEST_CASE("pool_rate: alarmed runs are counted apart and kept out of means and pooled counts") {
  const std::vector<SeedRun> runs = {
      run_at(24, 1, 140, 1, 0, 2),
      run_at(24, 2, 30, 20, 5, 5, "TRAY_MISSING: no tray at the pick position"),  // would drag S1 up
      run_at(24, 3, 142, 0, 1, 3),
      run_at(24, 4, 10, 0, 0, 0, "TIMEOUT: the run did not finish"),
      run_at(24, 6, 12, 0, 0, 0, "TRAY_MISSING: no tray at the pick position"),
      run_at(16, 1, 999, 999, 0, 0),  // another rate: ignored
  };
  const RateStudy st = pool_rate(24, runs, 72);
  CHECK(st.runs == 5);
  CHECK(st.completed == 2);
  CHECK(st.alarmed() == 3);
  REQUIRE(st.alarms.size() == 2);
  CHECK(st.alarms[0].first == "TRAY_MISSING");
  CHECK(st.alarms[0].second == std::vector<std::uint64_t>{2, 6});
  CHECK(st.alarms[1].first == "TIMEOUT");
  CHECK(st.alarms[1].second == std::vector<std::uint64_t>{4});
  CHECK(st.seedlings == 282);
  CHECK(st.pooled[kS1].count == 1);
  CHECK(st.pooled[kS2].count == 1);
  CHECK(st.pooled[kS3].count == 5);
  CHECK(st.pooled[kS].count == 275);
  CHECK_THAT(st.pooled[kS3].fraction, WithinAbs(5.0 / 282, 1e-12));
  CHECK_THAT(st.pooled[kS3].ci.lo, WithinAbs(rowfeed::tools::stats::wilson(5, 282).lo, 1e-15));
  CHECK_THAT(st.s3_per_run, WithinAbs(2.5, 1e-12));
  CHECK_THAT(*st.mean_success_pct, WithinAbs((100.0 * 137 / 140 + 100.0 * 138 / 142) / 2, 1e-9));
  CHECK_THAT(*st.min_success_pct, WithinAbs(100.0 * 138 / 142, 1e-9));  // seed 3: 97.18 %
  // the trial's 24/min group: 141 seedlings, S3 4 → p of 5/282 vs 4/141
  REQUIRE(st.trial);
  CHECK(st.trial_figures[kS3].count == 4);
  CHECK(st.trial_figures[kS3].n == 141);
  CHECK(st.trial_figures[kS].count == 136);
  REQUIRE(st.p_value[kS3]);
  CHECK_THAT(*st.p_value[kS3], WithinAbs(rowfeed::tools::stats::fisher_exact_two_sided(5, 277, 4, 137), 1e-15));
  CHECK_FALSE(st.significant(kS3));

  const std::string text = format_seed_study(SeedStudy{72, 2, 6, 1, "analytic", runs, {st}});
  CHECK(text.find("alarm: 3 of 5 runs at 24.0/min stopped: TRAY_MISSING (seeds 2, 6); TIMEOUT (seed 4)") !=
        std::string::npos);
}

TEST_CASE("pool_rate: no trial column off the trial's rates or tray, a significant difference is named") {
  const std::vector<SeedRun> runs = {run_at(30, 1, 140, 0, 0, 20), run_at(24, 1, 700, 0, 0, 0)};
  const RateStudy off = pool_rate(30, runs, 72);
  CHECK_FALSE(off.trial);
  CHECK_FALSE(off.p_value[kS3]);
  CHECK_FALSE(pool_rate(24, runs, 128).trial);
  // 0 drop failures in 700 against the trial's 4 of 141: Fisher p = C(137+700, ...) ... < 0.001
  const RateStudy at24 = pool_rate(24, runs, 72);
  REQUIRE(at24.p_value[kS3]);
  CHECK(*at24.p_value[kS3] < 0.001);
  CHECK(at24.significant(kS3));
  CHECK_FALSE(at24.significant(kS1));  // 0/700 vs 1/141: p = 141/841 = 0.168
  CHECK_THAT(*at24.p_value[kS1], WithinAbs(141.0 / 841.0, 1e-9));
  const std::string text = format_seed_study(SeedStudy{72, 2, 1, 1, "analytic", runs, {at24, off}});
  CHECK(text.find("S3 at 24/min: simulated 0.00 % [0.00, 0.55] vs trial 2.84 % [1.11, 7.07], p = ") !=
        std::string::npos);
  CHECK(text.find("alarms: none; all 2 runs completed") != std::string::npos);
}

TEST_CASE("run_seeds: with a tray sensor stuck every run stops on TRAY_MISSING and none is pooled") {
  rowfeed::rig::CycleTestOptions t;
  t.trays = 1;
  t.seed = 7;
  t.faults = {kFault};
  const SeedStudy s = run_seeds(rowfeed::test::config(), t, {24}, 3);
  REQUIRE(s.runs.size() == 3);
  CHECK(s.alarmed() == 3);
  int scored = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(s.runs[k].seed == 7 + k);
    CHECK_FALSE(s.runs[k].completed());
    CHECK(s.runs[k].alarm_name() == "TRAY_MISSING");
    scored += s.runs[k].seedlings;
  }
  CHECK(scored > 0);  // the runs did score seedlings before they stopped ...
  REQUIRE(s.rates.size() == 1);
  const RateStudy& r = s.rates[0];
  CHECK(r.completed == 0);
  CHECK(r.seedlings == 0);  // ... and none of them is in the pooled figures
  CHECK_FALSE(r.mean_success_pct);
  CHECK_FALSE(r.p_value[kS3]);
  const auto j = to_json(s);
  CHECK(j.at("alarmed_runs") == 3);
  CHECK(j.at("runs").size() == 3);
  CHECK(j.at("runs")[1].at("completed") == false);
  CHECK(j.at("runs")[1].at("seed") == 8);
  CHECK(j.at("runs")[1].at("alarm").get<std::string>().rfind("TRAY_MISSING: ", 0) == 0);
  CHECK(j.at("rates")[0].at("pooled").at("S3").is_null());
  CHECK(j.at("rates")[0].at("alarms")[0].at("seeds") == nlohmann::json({7, 8, 9}));
  CHECK(format_seed_study(s).find("alarm: 3 of 3 runs at 24.0/min stopped: TRAY_MISSING (seeds 7, 8, 9)") !=
        std::string::npos);
}

TEST_CASE("run_seeds: completed runs pool to the sums of their counts") {
  rowfeed::rig::CycleTestOptions t;
  t.trays = 1;
  const SeedStudy s = run_seeds(rowfeed::test::config(), t, {16, 24}, 2);
  REQUIRE(s.runs.size() == 4);
  REQUIRE(s.alarmed() == 0);  // (if the firmware's input filtering regresses, this says so first)
  for (std::size_t i = 0; i < 2; ++i) {
    const RateStudy& r = s.rates[i];
    const SeedRun &a = s.runs[2 * i], &b = s.runs[2 * i + 1];
    CHECK(a.rate_per_min == r.rate_per_min);
    CHECK(b.seed == a.seed + 1);
    CHECK(r.seedlings == a.seedlings + b.seedlings);
    CHECK(r.pooled[kS1].count == a.pick_failures + b.pick_failures);
    CHECK(r.pooled[kS3].count == a.drop_failures + b.drop_failures);
    CHECK(r.pooled[kS].count + r.pooled[kS1].count + r.pooled[kS2].count + r.pooled[kS3].count == r.seedlings);
    CHECK_THAT(*r.mean_success_pct, WithinAbs((a.success_pct + b.success_pct) / 2, 1e-9));
    REQUIRE(r.trial);
    CHECK(r.p_value[kS]);
  }
}

TEST_CASE("cycletest --seeds through the command line: alarmed runs give exit 3, the JSON marks them") {
  const auto dir = temp_dir("seeds_cli");
  const std::string json = (dir / "study.json").string();
  CLI::App app;
  register_cycletest(app);
  int code = 0;
  try {
    app.parse("cycletest --config-dir " ROWFEED_SOURCE_DIR "/config --log-level off --seeds 2 --rates 24 "
              "--trays 1 --no-progress --fault " + std::string(kFault) + " --json " + json,
              false);
  } catch (const CLI::RuntimeError& e) {
    code = e.get_exit_code();
  }
  CHECK(code == 3);
  const auto j = nlohmann::json::parse(slurp(json));  // written before the exit
  CHECK(j.at("alarmed_runs") == 2);
  CHECK(j.at("runs")[0].at("alarm_name") == "TRAY_MISSING");
  CHECK(j.at("rates")[0].at("completed_runs") == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("rowfeed exit codes: 3 for alarms (cycletest --seeds, trace, run), 4 for an output it cannot write") {
  if (!std::filesystem::exists(ROWFEED_BINARY_DIR "/tools/rowfeed")) {
    WARN("build/tools/rowfeed not built: exit codes not checked");
    return;
  }
  const auto dir = temp_dir("exit");
  std::string out;
  const std::string seeds = "cycletest --seeds 2 --rates 24 --trays 1 --no-progress --fault " + std::string(kFault);
  CHECK(run_rowfeed(seeds, &out) == 3);
  CHECK(out.find("alarm: 2 of 2 runs at 24.0/min stopped: TRAY_MISSING") != std::string::npos);
  CHECK(run_rowfeed(seeds + " --json " + dir.string() + "/no_such_folder/x.json", &out) == 4);
  CHECK(out.find("no_such_folder/x.json: cannot write") != std::string::npos);
  CHECK(run_rowfeed("trace --rows 20 --csv " + dir.string() + "/t.csv --fault " + kFault, &out) == 3);
  CHECK(out.find("ALARM: TRAY_MISSING") != std::string::npos);
  CHECK(run_rowfeed("trace --rows 1 --csv " + dir.string() + "/t.csv") == 0);
  CHECK(run_rowfeed("run --program feeder --fault " + std::string(kFault), &out) == 3);
  CHECK(out.find("ALARM TRAY_MISSING") != std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_CASE("plot rates from a --seeds JSON: pooled points with Wilson error bars, the trial's too") {
  // 16/min and 20/min have the trial; 30/min does not; 24/min has only an alarmed run.
  const std::vector<SeedRun> runs = {run_at(16, 1, 140, 0, 1, 0), run_at(16, 2, 138, 1, 0, 1),
                                     run_at(20, 1, 139, 0, 0, 2), run_at(30, 1, 141, 3, 0, 9),
                                     run_at(24, 1, 40, 0, 0, 0, "TRAY_MISSING: no tray")};
  SeedStudy s{72, 2, 2, 1, "analytic", runs, {}};
  for (double r : {16.0, 20.0, 24.0, 30.0}) s.rates.push_back(pool_rate(r, runs, 72));
  const auto dir = temp_dir("plot_seeds");
  const auto json = dir / "study.json";
  write_file_atomic(json.string(), to_json(s).dump(2));
  const std::string svg = make_plot(common(), "rates", json.string(), 72, 1, 1, {}, 0);
  // 4 figures (S, S1, S2, S3): simulated at 16, 20, 30 (24 has no completed run) = 12 bars;
  // the trial at 16, 20 and 24 = 12 bars.
  CHECK(count(svg, "<g class=\"error-bar\">") == 24);
  CHECK(svg.find(">hollow: HU et al. 2022 Table 7</text>") != std::string::npos);
  CHECK(svg.find(">bars: 95 % Wilson interval</text>") != std::string::npos);
  CHECK(svg.find("(1 alarmed runs left out)") != std::string::npos);
  // a single-run JSON still draws points without bars
  const std::string single = make_plot(common(), "rates", "", 72, 1, 1, {16}, 0);
  CHECK(count(single, "error-bar") == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("write_file_atomic: the whole text or an error naming the file, no temporary left") {
  const auto dir = temp_dir("atomic");
  const auto p = dir / "out.json";
  write_file_atomic(p.string(), "first\n");
  write_file_atomic(p.string(), "second, longer\n");
  CHECK(slurp(p) == "second, longer\n");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  CHECK(files == 1);
  const std::string missing = (dir / "nope" / "x.svg").string();
  try {
    write_file_atomic(missing, "x");
    FAIL("no error");
  } catch (const WriteError& e) {
    CHECK(std::string(e.what()).rfind(missing + ": cannot write", 0) == 0);
  }
  CHECK_THROWS_AS(write_file_atomic(dir.string(), "x"), WriteError);  // a folder
  std::filesystem::remove_all(dir);
}

TEST_CASE("write_file_atomic: a device is written in place, never replaced by a file") {
  // Renaming a temporary over /dev/full would turn the device into a regular file (as root).
  REQUIRE(std::filesystem::is_character_file("/dev/full"));
  try {
    write_file_atomic("/dev/full", "x");
    FAIL("no error");
  } catch (const WriteError& e) {
    CHECK_THAT(e.what(), Catch::Contains("/dev/full: cannot write: write"));
  }
  CHECK(std::filesystem::is_character_file("/dev/full"));
  write_file_atomic("/dev/null", "discarded\n");
  CHECK(std::filesystem::is_character_file("/dev/null"));
}

TEST_CASE("run_seeds: the same study on one thread and on three") {
  rowfeed::rig::CycleTestOptions t;
  t.trays = 1;
  const SeedStudy one = run_seeds(rowfeed::test::config(), t, {24}, 3, {}, 1);
  const SeedStudy three = run_seeds(rowfeed::test::config(), t, {24}, 3, {}, 3);
  REQUIRE(one.runs.size() == 3);
  REQUIRE(three.runs.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(one.runs[i].seed == three.runs[i].seed);
    CHECK(one.runs[i].seed == 1 + i);
    CHECK(one.runs[i].drop_failures == three.runs[i].drop_failures);
    CHECK(one.runs[i].pick_failures == three.runs[i].pick_failures);
    CHECK(one.runs[i].success_pct == three.runs[i].success_pct);
  }
  CHECK(one.rates[0].pooled[kS].count == three.rates[0].pooled[kS].count);
}
