#include "tools/reports/seed_study.hpp"

#include "tools/reports/text.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace rowfeed::tools {

namespace {

/// A p-value for people: three decimals, or the exponent when it is below 0.001.
std::string p_text(double p) { return p >= 0.001 ? fmt("%.3f", p) : fmt("%.1e", p); }

/// "0.93 % [0.62, 1.40]"
std::string pct_ci(const Proportion& x) {
  return fmt("%.2f %% [%.2f, %.2f]", 100 * x.fraction, 100 * x.ci.lo, 100 * x.ci.hi);
}

std::string rate_text(double r) { return fmt("%g/min", r); }

std::string seed_list(const std::vector<std::uint64_t>& seeds) {
  constexpr std::size_t kShown = 12;
  std::string s;
  for (std::size_t i = 0; i < seeds.size() && i < kShown; ++i)
    s += (i ? ", " : "") + std::to_string(seeds[i]);
  if (seeds.size() > kShown) s += fmt(", ... %zu more", seeds.size() - kShown);
  return (seeds.size() == 1 ? "seed " : "seeds ") + s;
}

std::array<int, kFigures> counts(int seedlings, int s1, int s2, int s3) {
  return {s1, s2, s3, seedlings - s1 - s2 - s3};
}

nlohmann::json to_json(const Proportion& p) {
  return {{"count", p.count}, {"n", p.n}, {"fraction", p.fraction}, {"lo", p.ci.lo}, {"hi", p.ci.hi}};
}

}  // namespace

std::optional<TrialRow> trial_row(int tray_cells, double rate_per_min) {
  if (tray_cells != 72) return std::nullopt;
  for (const auto& t : kTrialTable7)
    if (std::abs(t.rate_per_min - rate_per_min) < 1e-9) return t;
  return std::nullopt;
}

Proportion proportion(int count, int n) {
  Proportion p;
  p.count = count;
  p.n = n;
  p.fraction = n > 0 ? static_cast<double>(count) / n : 0.0;
  p.ci = stats::wilson(count, n);
  return p;
}

std::string SeedRun::alarm_name() const {
  if (!alarm) return {};
  return alarm->substr(0, alarm->find(':'));
}

SeedRun seed_run(std::uint64_t seed, const rig::RateResult& r) {
  SeedRun s;
  s.seed = seed;
  s.rate_per_min = r.rate_per_min;
  s.alarm = r.alarm;
  s.seedlings = r.seedlings;
  s.pick_failures = r.pick_failures;
  s.broken = r.broken;
  s.drop_failures = r.drop_failures;
  s.late_cycles = r.late_cycles;
  s.success_pct = r.success_pct;
  return s;
}

RateStudy pool_rate(double rate_per_min, const std::vector<SeedRun>& runs, int tray_cells) {
  RateStudy st;
  st.rate_per_min = rate_per_min;
  int s1 = 0, s2 = 0, s3 = 0;
  double sum_pct = 0, min_pct = 100;
  for (const auto& r : runs) {
    if (std::abs(r.rate_per_min - rate_per_min) > 1e-9) continue;
    ++st.runs;
    if (!r.completed()) {
      const std::string name = r.alarm_name();
      auto it = std::find_if(st.alarms.begin(), st.alarms.end(), [&](const auto& a) { return a.first == name; });
      if (it == st.alarms.end()) it = st.alarms.insert(st.alarms.end(), {name, {}});
      it->second.push_back(r.seed);
      continue;
    }
    ++st.completed;
    if (r.late_cycles > 0) ++st.late_runs;
    st.seedlings += r.seedlings;
    s1 += r.pick_failures;
    s2 += r.broken;
    s3 += r.drop_failures;
    sum_pct += r.success_pct;
    min_pct = std::min(min_pct, r.success_pct);
  }
  if (st.completed > 0) {
    const double n = st.completed;
    st.mean_success_pct = sum_pct / n;
    st.min_success_pct = min_pct;
    st.s1_per_run = s1 / n;
    st.s2_per_run = s2 / n;
    st.s3_per_run = s3 / n;
  }
  const auto sim = counts(st.seedlings, s1, s2, s3);
  for (std::size_t f = 0; f < kFigures; ++f) st.pooled[f] = proportion(sim[f], st.seedlings);
  st.trial = trial_row(tray_cells, rate_per_min);
  if (st.trial) {
    const auto& t = *st.trial;
    const auto tr = counts(t.seedlings, t.s1, t.s2, t.s3);
    for (std::size_t f = 0; f < kFigures; ++f) {
      st.trial_figures[f] = proportion(tr[f], t.seedlings);
      if (st.seedlings > 0)
        st.p_value[f] = stats::fisher_exact_two_sided(sim[f], st.seedlings - sim[f], tr[f], t.seedlings - tr[f]);
    }
  }
  return st;
}

int SeedStudy::alarmed() const {
  return static_cast<int>(std::count_if(runs.begin(), runs.end(), [](const SeedRun& r) { return !r.completed(); }));
}

namespace {

// Runs that share nothing but the configuration may go side by side: each builds its own
// rig and world and is deterministic on its own, and its result lands in its own slot, so the
// study is the same bits on any number of threads. A plant-server (one world), the DEM (its
// own threads) and callbacks keep to one.
unsigned study_threads(const rig::CycleTestOptions& base, int runs, unsigned asked) {
  if (base.backend.hal != "sim" || base.plug == "dem" || base.on_pick || base.on_scan || base.adjust_recipe) return 1;
  const unsigned want = asked > 0 ? asked : std::thread::hardware_concurrency();
  return std::clamp(want, 1u, static_cast<unsigned>(std::max(runs, 1)));
}

}  // namespace

SeedStudy run_seeds(const rig::ConfigFolder& config, const rig::CycleTestOptions& base, const std::vector<double>& rates,
                    int seeds, const StudyProgress& progress, unsigned threads_asked) {
  SeedStudy s;
  s.tray_cells = base.tray_cells;
  s.trays = base.trays;
  s.seeds = seeds;
  s.first_seed = base.seed;
  s.plug = base.plug;
  const int total = static_cast<int>(rates.size()) * std::max(seeds, 0);
  std::vector<std::optional<SeedRun>> runs(static_cast<std::size_t>(total));
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(total));
  std::atomic<int> next{0};
  std::mutex report;
  int done = 0;
  if (progress && total > 0) progress(0, total, rates.front(), base.seed);
  auto work = [&] {
    for (int i; (i = next.fetch_add(1)) < total;) {
      const double rate = rates[static_cast<std::size_t>(i / seeds)];
      rig::CycleTestOptions t = base;
      t.seed = base.seed + static_cast<std::uint64_t>(i % seeds);
      const auto slot = static_cast<std::size_t>(i);
      try {
        runs[slot] = seed_run(t.seed, rig::run_cycle_test(config, t, rate));
      } catch (...) {
        errors[slot] = std::current_exception();
        next = total;  // the first failure in run order is rethrown; start no more
      }
      const std::lock_guard<std::mutex> lock(report);
      ++done;
      if (progress && done < total) progress(done, total, rate, t.seed);
    }
  };
  const unsigned threads = study_threads(base, total, threads_asked);
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < threads; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (auto& r : runs) s.runs.push_back(std::move(*r));
  if (progress && total > 0) progress(total, total, rates.back(), s.runs.back().seed);
  for (double rate : rates) s.rates.push_back(pool_rate(rate, s.runs, s.tray_cells));
  return s;
}

std::string format_seed_study(const SeedStudy& s) {
  std::string o;
  o += fmt("cycle test, %d seeds (%llu to %llu), %d-cell trays x %d per run, plug model %s\n", s.seeds,
           static_cast<unsigned long long>(s.first_seed),
           static_cast<unsigned long long>(s.first_seed + static_cast<std::uint64_t>(std::max(0, s.seeds - 1))),
           s.tray_cells, s.trays, s.plug.c_str());
  o += "per run, over the completed runs (alarmed runs are left out):\n";
  o += fmt("%-9s %5s %5s %6s %9s %8s %7s %7s %7s\n", "rate/min", "runs", "done", "alarm", "mean S %", "min S %",
           "S1/run", "S2/run", "S3/run");
  for (const auto& r : s.rates) {
    if (r.completed > 0)
      o += fmt("%-9.1f %5d %5d %6d %9.2f %8.2f %7.2f %7.2f %7.2f\n", r.rate_per_min, r.runs, r.completed,
               r.alarmed(), *r.mean_success_pct, *r.min_success_pct, r.s1_per_run, r.s2_per_run, r.s3_per_run);
    else
      o += fmt("%-9.1f %5d %5d %6d %9s %8s %7s %7s %7s\n", r.rate_per_min, r.runs, r.completed, r.alarmed(), "-",
               "-", "-", "-", "-");
  }

  const bool any_trial = std::any_of(s.rates.begin(), s.rates.end(), [](const RateStudy& r) { return r.trial.has_value(); });
  o += "\npooled over the completed runs: count/seedlings, %, 95 % Wilson interval";
  o += any_trial ? fmt("; trial: %s; p: Fisher's exact test, two-sided, * p < 0.05\n", kTrialSource) : "\n";
  if (any_trial)
    o += fmt("%-9s %-3s %13s %25s %11s %25s %8s\n", "rate/min", "", "simulated", "sim. % [95 % interval]",
             "trial", "trial % [95 % interval]", "p");
  else
    o += fmt("%-9s %-3s %13s %25s\n", "rate/min", "", "simulated", "sim. % [95 % interval]");
  int tests = 0;
  std::vector<std::string> significant;
  for (const auto& r : s.rates) {
    for (std::size_t f = 0; f < kFigures; ++f) {
      const Proportion& p = r.pooled[f];
      const std::string lead = f == 0 ? fmt("%-9.1f", r.rate_per_min) : std::string(9, ' ');
      const std::string sim = r.seedlings > 0
                                  ? fmt("%13s %25s", fmt("%d/%d", p.count, p.n).c_str(), pct_ci(p).c_str())
                                  : fmt("%13s %25s", "0/0", r.completed ? "no seedlings" : "no completed run");
      o += lead + fmt(" %-3s ", kFigureNames[f]) + sim;
      if (r.trial) {
        const Proportion& t = r.trial_figures[f];
        o += fmt(" %11s %25s", fmt("%d/%d", t.count, t.n).c_str(), pct_ci(t).c_str());
        if (r.p_value[f]) {
          ++tests;
          o += fmt(" %8s%s", p_text(*r.p_value[f]).c_str(), r.significant(f) ? " *" : "");
          if (r.significant(f))
            significant.push_back(fmt("%s at %s: simulated %s vs trial %s, p = %s", kFigureNames[f],
                                      rate_text(r.rate_per_min).c_str(), pct_ci(p).c_str(), pct_ci(t).c_str(),
                                      p_text(*r.p_value[f]).c_str()));
        } else {
          o += fmt(" %8s", "-");
        }
      } else if (any_trial) {
        o += fmt(" %11s %25s %8s", "-", "no trial", "-");
      }
      o += "\n";
    }
  }
  o += "S1 not picked, S2 broken plug, S3 missed the cup, S success (of the seedlings present)\n";
  if (tests > 0) {
    if (significant.empty()) {
      o += fmt("no difference from the trial is significant at p < 0.05 (%d tests)\n", tests);
    } else {
      o += fmt("significant differences from the trial (p < 0.05; %zu of %d tests, not corrected for multiple "
               "tests):\n", significant.size(), tests);
      for (const auto& line : significant) o += "  " + line + "\n";
    }
  }
  for (const auto& r : s.rates)
    if (r.late_runs > 0)
      o += fmt("warning: at %s %d of %d completed runs had rows that started late\n",
               rate_text(r.rate_per_min).c_str(), r.late_runs, r.completed);
  const int alarmed = s.alarmed();
  if (alarmed == 0) {
    o += fmt("alarms: none; all %d runs completed\n", s.total_runs());
  } else {
    for (const auto& r : s.rates) {
      if (r.alarmed() == 0) continue;
      std::string names;
      for (const auto& [name, seeds] : r.alarms)
        names += (names.empty() ? "" : "; ") + name + " (" + seed_list(seeds) + ")";
      o += fmt("alarm: %d of %d runs at %.1f/min stopped: %s\n", r.alarmed(), r.runs, r.rate_per_min, names.c_str());
    }
    o += fmt("%d of %d runs stopped on an alarm and are not in the figures above\n", alarmed, s.total_runs());
  }
  return o;
}

nlohmann::json to_json(const SeedStudy& s) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : s.runs)
    runs.push_back({{"seed", r.seed},
                    {"rate_per_min", r.rate_per_min},
                    {"completed", r.completed()},
                    {"alarm", r.alarm ? nlohmann::json(*r.alarm) : nlohmann::json(nullptr)},
                    {"alarm_name", r.alarm ? nlohmann::json(r.alarm_name()) : nlohmann::json(nullptr)},
                    {"seedlings", r.seedlings},
                    {"pick_failures", r.pick_failures},
                    {"broken", r.broken},
                    {"drop_failures", r.drop_failures},
                    {"late_cycles", r.late_cycles},
                    {"success_pct", std::round(r.success_pct * 100) / 100}});
  nlohmann::json rates = nlohmann::json::array();
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  for (const auto& r : s.rates) {
    nlohmann::json alarms = nlohmann::json::array();
    for (const auto& [name, seeds] : r.alarms) alarms.push_back({{"alarm", name}, {"seeds", seeds}});
    nlohmann::json pooled = {{"seedlings", r.seedlings}};
    for (std::size_t f = 0; f < kFigures; ++f)
      pooled[kFigureNames[f]] = r.seedlings > 0 ? to_json(r.pooled[f]) : nlohmann::json(nullptr);
    nlohmann::json j = {{"rate_per_min", r.rate_per_min},
                        {"runs", r.runs},
                        {"completed_runs", r.completed},
                        {"alarmed_runs", r.alarmed()},
                        {"late_runs", r.late_runs},
                        {"alarms", alarms},
                        {"mean_success_pct", opt(r.mean_success_pct)},
                        {"min_success_pct", opt(r.min_success_pct)},
                        {"pick_failures_per_run", r.completed ? nlohmann::json(r.s1_per_run) : nlohmann::json(nullptr)},
                        {"broken_per_run", r.completed ? nlohmann::json(r.s2_per_run) : nlohmann::json(nullptr)},
                        {"drop_failures_per_run", r.completed ? nlohmann::json(r.s3_per_run) : nlohmann::json(nullptr)},
                        {"pooled", pooled},
                        {"trial", nullptr},
                        {"tests", nullptr}};
    if (r.trial) {
      nlohmann::json t = {{"source", kTrialSource}, {"cells", r.trial->cells}, {"seedlings", r.trial->seedlings}};
      nlohmann::json tests = {{"method", "Fisher's exact test, two-sided"}, {"alpha", 0.05}};
      for (std::size_t f = 0; f < kFigures; ++f) {
        t[kFigureNames[f]] = to_json(r.trial_figures[f]);
        tests[kFigureNames[f]] = r.p_value[f] ? nlohmann::json{{"p", *r.p_value[f]}, {"significant", r.significant(f)}}
                                              : nlohmann::json(nullptr);
      }
      j["trial"] = t;
      j["tests"] = tests;
    }
    rates.push_back(j);
  }
  return {{"tray", s.tray_cells},        {"trays", s.trays},
          {"seed", s.first_seed},        {"seeds", s.seeds},
          {"plug", s.plug},              {"interval", {{"method", "Wilson score"}, {"confidence", 0.95}, {"z", stats::kZ95}}},
          {"alarmed_runs", s.alarmed()}, {"total_runs", s.total_runs()},
          {"runs", runs},                {"rates", rates}};
}

}  // namespace rowfeed::tools
