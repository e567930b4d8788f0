// The report of a sweep: per-point summaries, range analysis, ANOVA, main effects, and their
// JSON, CSV, text and SVG forms. A function of the design and the runs only.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "tools/reports/atomic_file.hpp"
#include "tools/reports/plot_svg.hpp"
#include "tools/reports/sweep.hpp"

namespace rowfeed::tools::sweep {

namespace {

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string letter(std::size_t f) { return std::string(1, static_cast<char>('A' + f)); }

bool is_tian_l9(const Design& d) {
  const auto& f = d.request.factors;
  return d.request.kind == Kind::l9 && f.size() == 4 && f[0].name == "tray.cells" &&
         f[0].levels == std::vector<double>{72, 105, 128} && f[1].name == "seedlings.moisture_mean_pct" &&
         f[1].levels == std::vector<double>{30, 40, 50} && f[2].name == "seedlings.height_mean_mm" &&
         f[2].levels == std::vector<double>{40, 50, 60} && f[3].name == "recipe.insertion_depth_mm" &&
         f[3].levels == std::vector<double>{36, 38, 40};
}

std::string unit_of(const std::string& name) { return parameter(name).unit; }

// A point's number and factor values ("-": at its base value), under point_heads().
std::string point_columns(const Design& d, int p) {
  std::string row = fmt("%5.0f", p + 1.0);
  for (const auto& v : d.values[static_cast<std::size_t>(p)]) row += v ? fmt("%8.4g", *v) : std::string("       -");
  return row;
}

std::string point_heads(std::size_t factors) {
  std::string head = "point";
  for (std::size_t f = 0; f < factors; ++f) head += std::string(8 - 1, ' ') + letter(f);
  return head;
}

nlohmann::json opt_json(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

std::string pm(const Estimate& e, int width) {
  std::string s = fmt("%.2f", e.value);
  if (e.half_width) s += fmt("±%.2f", *e.half_width);
  char b[64];
  std::snprintf(b, sizeof b, "%*s", width + (e.half_width ? 1 : 0), s.c_str());  // ± is 2 bytes
  return b;
}

}  // namespace

Report make_report(const Design& d, std::vector<RunRecord> runs) {
  Report r;
  r.design = d;
  r.runs = std::move(runs);
  const std::size_t nf = d.request.factors.size();
  r.points.resize(static_cast<std::size_t>(d.points()));
  for (const auto& run : r.runs) {
    PointSummary& p = r.points[static_cast<std::size_t>(run.point)];
    if (run.result.alarm) {
      ++p.alarmed;
      ++r.alarmed;
      continue;
    }
    ++p.completed;
    p.cells += run.cells;
    p.seedlings += run.result.seedlings;
    p.s1 += run.result.pick_failures;
    p.s2 += run.result.broken;
    p.s3 += run.result.drop_failures;
    p.mean_s_pct += run.result.success_pct;
    p.y_by_replicate.push_back(response_value(d, run));
  }
  for (auto& p : r.points) {
    if (p.completed > 0) {
      p.mean_s_pct /= p.completed;
      p.mean_y = doe::mean_ci95(p.y_by_replicate).mean;
    }
    const stats::Interval ci = stats::wilson(p.seedlings - p.s1 - p.s2 - p.s3, p.seedlings);
    p.s_ci = {100 * ci.lo, 100 * ci.hi};
  }
  if (d.request.study == Study::dem_pick) {
    for (const Response& resp : responses(Study::dem_pick)) {
      std::vector<std::vector<double>> by_point(r.points.size());
      for (const auto& run : r.runs)
        if (!run.result.alarm && run.pick)
          by_point[static_cast<std::size_t>(run.point)].push_back(response_value(run, resp.name));
      for (std::size_t p = 0; p < r.points.size(); ++p) r.points[p].figures.push_back(doe::mean_ci95(by_point[p]));
    }
  }

  // Main effects. A level's mean is over every completed run at it; its interval is over
  // the seeds (the level's mean for each seed alone), since the runs at one level of an
  // orthogonal design differ in the other factors. Monte-Carlo: the runs in each quarter of
  // the range, the interval over those runs.
  const int seeds_n = d.request.seeds;
  r.effects.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Factor& fac = d.request.factors[f];
    const int bins = fac.uniform ? 4 : static_cast<int>(fac.levels.size());
    std::vector<std::vector<double>> obs(static_cast<std::size_t>(bins));
    std::vector<std::vector<double>> sum(static_cast<std::size_t>(bins), std::vector<double>(static_cast<std::size_t>(seeds_n)));
    std::vector<std::vector<int>> got(static_cast<std::size_t>(bins), std::vector<int>(static_cast<std::size_t>(seeds_n)));
    std::vector<int> points_at(static_cast<std::size_t>(bins));
    auto bin_of = [&](int p) {
      if (!fac.uniform) return d.levels[static_cast<std::size_t>(p)][f];
      const double v = *d.values[static_cast<std::size_t>(p)][f];
      return std::clamp(static_cast<int>((v - fac.lo) / (fac.hi - fac.lo) * bins), 0, bins - 1);
    };
    for (int p = 0; p < d.points(); ++p)
      if (const int b = bin_of(p); b >= 0) ++points_at[static_cast<std::size_t>(b)];
    for (const auto& run : r.runs) {
      const int b = bin_of(run.point);
      if (b < 0 || run.result.alarm) continue;
      const double y = response_value(d, run);
      obs[static_cast<std::size_t>(b)].push_back(y);
      sum[static_cast<std::size_t>(b)][static_cast<std::size_t>(run.replicate)] += y;
      ++got[static_cast<std::size_t>(b)][static_cast<std::size_t>(run.replicate)];
    }
    for (int b = 0; b < bins; ++b) {
      const auto k = static_cast<std::size_t>(b);
      LevelEffect e;
      e.value = fac.uniform ? fac.lo + (fac.hi - fac.lo) * (b + 0.5) / bins : fac.levels[k];
      e.runs = static_cast<int>(obs[k].size());
      e.y = doe::mean_ci95(obs[k]);
      if (!fac.uniform) {
        std::vector<double> per_seed;
        for (int s = 0; s < seeds_n; ++s)
          if (got[k][static_cast<std::size_t>(s)] == points_at[k] && points_at[k] > 0)
            per_seed.push_back(sum[k][static_cast<std::size_t>(s)] / points_at[k]);
        e.y.half_width = static_cast<int>(per_seed.size()) == seeds_n ? doe::mean_ci95(per_seed).half_width : std::nullopt;
      }
      r.effects[f].push_back(e);
    }
  }
  if (r.alarmed > 0) return r;  // no analysis over runs that did not finish

  const int seeds = d.request.seeds;
  if (d.request.kind == Kind::l9 || d.request.kind == Kind::factorial) {
    std::vector<int> counts;
    for (const auto& f : d.request.factors) counts.push_back(static_cast<int>(f.levels.size()));
    std::vector<double> means;
    for (const auto& p : r.points) means.push_back(p.mean_y);
    r.ranges = doe::range_analysis(d.levels, counts, means);
    // doe::range_analysis calls the largest K best; some responses are damage.
    if (!response(d.request.study, d.request.response).higher_is_better)
      for (auto& row : *r.ranges)
        row.best_level = static_cast<int>(std::min_element(row.k_mean.begin(), row.k_mean.end()) - row.k_mean.begin());
    // ANOVA over every run (the point's levels repeated per seed): one seed is TIAN 2023's
    // method; with more, the residual holds the seed-to-seed scatter.
    doe::LevelTable table;
    std::vector<double> y;
    for (const auto& run : r.runs) {
      table.push_back(d.levels[static_cast<std::size_t>(run.point)]);
      y.push_back(response_value(d, run));
    }
    r.anova = doe::anova(table, counts, y);
    // Intervals of K and R: the analysis of each seed alone, its spread around the figures.
    r.k_ci.resize(nf);
    r.range_ci.resize(nf);
    std::vector<std::vector<std::vector<double>>> k_seed(nf);
    std::vector<std::vector<double>> r_seed(nf);
    for (int s = 0; s < seeds && seeds > 1; ++s) {
      std::vector<double> ys;
      for (const auto& p : r.points) ys.push_back(p.y_by_replicate[static_cast<std::size_t>(s)]);
      const auto rows = doe::range_analysis(d.levels, counts, ys);
      for (std::size_t f = 0; f < nf; ++f) {
        k_seed[f].resize(rows[f].k_sum.size());
        for (std::size_t i = 0; i < rows[f].k_sum.size(); ++i) k_seed[f][i].push_back(rows[f].k_sum[i]);
        r_seed[f].push_back(rows[f].range);
      }
    }
    auto around = [](double centre, const std::vector<double>& per_seed) {
      return Estimate{centre, doe::mean_ci95(per_seed).half_width};
    };
    for (std::size_t f = 0; f < nf; ++f) {
      for (std::size_t i = 0; i < (*r.ranges)[f].k_sum.size(); ++i)
        r.k_ci[f].push_back(around((*r.ranges)[f].k_sum[i], seeds > 1 ? k_seed[f][i] : std::vector<double>{}));
      r.range_ci[f] = around((*r.ranges)[f].range, r_seed[f]);
    }
  }
  if (d.request.kind == Kind::single || d.request.kind == Kind::hu2022) {
    for (std::size_t f = 0; f < nf; ++f) {
      // Every point runs the same seeds (common random numbers), so the seed is a block: the
      // error is the level x seed interaction, without the seed-to-seed scatter.
      doe::LevelTable table;
      std::vector<double> y;
      for (const auto& run : r.runs) {
        const int lv = d.levels[static_cast<std::size_t>(run.point)][f];
        if (lv < 0) continue;
        table.push_back(seeds > 1 ? std::vector<int>{lv, run.replicate} : std::vector<int>{lv});
        y.push_back(response_value(d, run));
      }
      std::vector<int> counts{static_cast<int>(d.request.factors[f].levels.size())};
      if (seeds > 1) counts.push_back(seeds);
      r.single_anova.push_back(doe::anova(table, counts, y));
    }
  }
  return r;
}

nlohmann::json to_json(const Report& r) {
  const Design& d = r.design;
  const auto& factors = d.request.factors;
  nlohmann::json j = {{"design", d.identity()}, {"digest", d.digest()}, {"response", d.request.response},
                      {"runs_total", static_cast<int>(r.runs.size())}, {"alarmed_runs", r.alarmed}};
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& run : r.runs) runs.push_back(to_json(run));
  j["runs"] = runs;
  nlohmann::json points = nlohmann::json::array();
  for (int p = 0; p < d.points(); ++p) {
    const PointSummary& s = r.points[static_cast<std::size_t>(p)];
    nlohmann::json values = nlohmann::json::object();
    for (std::size_t f = 0; f < factors.size(); ++f)
      values[factors[f].name] = opt_json(d.values[static_cast<std::size_t>(p)][f]);
    points.push_back({{"point", p}, {"values", values}, {"levels", d.levels[static_cast<std::size_t>(p)]},
                      {"completed", s.completed}, {"alarmed", s.alarmed}, {"cells", s.cells},
                      {"seedlings", s.seedlings}, {"s1", s.s1}, {"s2", s.s2}, {"s3", s.s3},
                      {"success_pct", s.mean_s_pct}, {"success_ci95_pct", {s.s_ci.lo, s.s_ci.hi}},
                      {"response", s.mean_y}});
    if (!s.figures.empty()) {
      nlohmann::json fig = nlohmann::json::object();
      const auto& names = responses(d.request.study);
      for (std::size_t k = 0; k < names.size(); ++k)
        fig[names[k].name] = {{"mean", s.figures[k].mean}, {"ci95_half_width", opt_json(s.figures[k].half_width)}};
      points.back()["pick"] = fig;
    }
  }
  j["points"] = points;
  nlohmann::json effects = nlohmann::json::array();
  for (std::size_t f = 0; f < factors.size(); ++f) {
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& e : r.effects[f])
      levels.push_back({{"value", e.value}, {"runs", e.runs}, {"mean", e.runs ? nlohmann::json(e.y.mean) : nlohmann::json(nullptr)},
                        {"ci95_half_width", opt_json(e.y.half_width)}});
    effects.push_back({{"factor", factors[f].name}, {"levels", levels}});
  }
  j["main_effects"] = effects;
  if (r.ranges) {
    nlohmann::json ra = nlohmann::json::array();
    for (std::size_t f = 0; f < factors.size(); ++f) {
      const auto& row = (*r.ranges)[f];
      nlohmann::json half = nlohmann::json::array();
      for (const auto& e : r.k_ci[f]) half.push_back(opt_json(e.half_width));
      ra.push_back({{"factor", factors[f].name}, {"label", letter(f)}, {"k", row.k_sum}, {"k_mean", row.k_mean},
                    {"k_ci95_half_width", half}, {"range", row.range},
                    {"range_ci95_half_width", opt_json(r.range_ci[f].half_width)},
                    {"best_level", row.best_level + 1}, {"best_value", factors[f].levels[static_cast<std::size_t>(row.best_level)]}});
    }
    j["range_analysis"] = ra;
    nlohmann::json order = nlohmann::json::array();
    for (int f : doe::factor_order(*r.ranges)) order.push_back(factors[static_cast<std::size_t>(f)].name);
    j["factor_order"] = order;
  }
  auto anova_json = [&](const doe::Anova& a, const std::vector<std::string>& names) {
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t f = 0; f < a.factors.size(); ++f) {
      const auto& x = a.factors[f];
      rows.push_back({{"factor", names[f]}, {"ss", x.ss}, {"df", x.df}, {"ms", x.ms}, {"f", opt_json(x.f)},
                      {"p", opt_json(x.p)}, {"significance", doe::significance(x.p)},
                      {"pooled_into_error", x.pooled_into_error}});
    }
    return nlohmann::json{{"sources", rows},
                          {"error", {{"ss", a.ss_error}, {"df", a.df_error}, {"ms", a.ms_error},
                                     {"kind", a.residual_error ? "residual" : (a.df_error > 0 ? "pooled" : "none")}}},
                          {"total", {{"ss", a.ss_total}, {"df", a.df_total}}}};
  };
  if (r.anova) {
    std::vector<std::string> names;
    for (const auto& f : factors) names.push_back(f.name);
    j["anova"] = anova_json(*r.anova, names);
  }
  if (!r.single_anova.empty()) {
    nlohmann::json s = nlohmann::json::array();
    for (std::size_t f = 0; f < factors.size(); ++f)
      if (r.single_anova[f]) s.push_back(anova_json(*r.single_anova[f], {factors[f].name, "seed (block)"}));
    j["single_factor_anova"] = s;
  }
  return j;
}

std::string to_csv(const Report& r) {
  const auto& factors = r.design.request.factors;
  std::string out = "run,point,replicate,seed";
  for (const auto& f : factors) out += "," + f.name;
  out += ",cells,seedlings,s1,s2,s3,success_pct,late_cycles,alarm";
  const bool picks = r.design.request.study == Study::dem_pick;
  if (picks) out += ",lifted,broken,released,mass_lost_pct,pull_out_n,grip_n,bonds_broken_pct,force_p90_n,overlap_p90_mm";
  out += "\n";
  for (const auto& run : r.runs) {
    out += std::to_string(run.run) + "," + std::to_string(run.point) + "," + std::to_string(run.replicate) + "," +
           std::to_string(run.result.seed);
    for (std::size_t f = 0; f < factors.size(); ++f) {
      const auto& v = r.design.values[static_cast<std::size_t>(run.point)][f];
      out += "," + (v ? fmt("%.12g", *v) : std::string());
    }
    out += "," + std::to_string(run.cells) + "," + std::to_string(run.result.seedlings) + "," + std::to_string(run.result.pick_failures) + "," +
           std::to_string(run.result.broken) + "," + std::to_string(run.result.drop_failures) + "," + fmt("%.4f", run.result.success_pct) + "," +
           std::to_string(run.result.late_cycles) + ",";
    if (run.result.alarm) {
      std::string a = *run.result.alarm;
      for (char& c : a)
        if (c == '"') c = '\'';
      out += "\"" + a + "\"";
    }
    if (picks && run.pick) {
      const PickFigures& f = *run.pick;
      out += "," + std::to_string(f.lifted) + "," + std::to_string(f.broken) + "," + std::to_string(f.released);
      for (double v : {f.mass_lost_pct, f.pull_out_n, f.grip_n, f.bonds_broken_pct, f.force_p90_n, f.overlap_p90_mm})
        out += "," + fmt("%.6g", v);
    }
    out += "\n";
  }
  return out;
}

std::string format_report(const Report& r) {
  const Design& d = r.design;
  const DesignRequest& q = d.request;
  const auto& factors = q.factors;
  const std::size_t nf = factors.size();
  const bool tian = is_tian_l9(d);
  std::string o;
  char b[512];
  auto line = [&o](const std::string& s) { o += s + "\n"; };
  const bool picks = q.study == Study::dem_pick;
  const Response& resp = response(q.study, q.response);
  const std::string y_name = picks ? resp.name + (resp.unit.empty() ? "" : " (" + resp.unit + ")") : "S %";
  const char* what = q.kind == Kind::l9           ? "orthogonal test L9(3^4) (TIAN 2023 Tables 3-5)"
                     : q.kind == Kind::factorial  ? "full factorial"
                     : q.kind == Kind::single     ? "one factor at a time (TIAN 2023 Fig. 11 style)"
                     : q.kind == Kind::hu2022     ? "HU 2022's depth x clamp-start study (Figs. 16-21), one factor at a time"
                                                  : "Monte-Carlo, uniform draws";
  if (picks)
    std::snprintf(b, sizeof b, "sweep %s: %s, %d points x %d seed%s = %d runs; one DEM pick a run on HU 2022's claw path (with the drop), %d-cell tray, seeds %llu..%llu; response %s, %s is better",
                  d.digest().c_str(), what, d.points(), q.seeds, q.seeds > 1 ? "s" : "", d.runs(), q.tray_cells,
                  static_cast<unsigned long long>(q.base_seed),
                  static_cast<unsigned long long>(q.base_seed + static_cast<std::uint64_t>(q.seeds) - 1), y_name.c_str(),
                  resp.higher_is_better ? "higher" : "lower");
  else
    std::snprintf(b, sizeof b, "sweep %s: %s, %d points x %d seed%s = %d runs; %d-cell default tray, %d tray%s a run at %g/min, seeds %llu..%llu, plug model %s",
                  d.digest().c_str(), what, d.points(), q.seeds, q.seeds > 1 ? "s" : "", d.runs(), q.tray_cells, q.trays, q.trays > 1 ? "s" : "",
                  q.rate_per_min, static_cast<unsigned long long>(q.base_seed),
                  static_cast<unsigned long long>(q.base_seed + static_cast<std::uint64_t>(q.seeds) - 1), q.plug.c_str());
  line(b);
  for (std::size_t f = 0; f < nf; ++f) {
    std::string levels;
    if (factors[f].uniform)
      levels = "uniform on [" + fmt("%g", factors[f].lo) + ", " + fmt("%g", factors[f].hi) + "]";
    else
      for (double v : factors[f].levels) levels += (levels.empty() ? "" : " / ") + fmt("%g", v);
    const std::string u = unit_of(factors[f].name);
    line("  " + letter(f) + " = " + factors[f].name + (u.empty() ? "" : " (" + u + ")") + ": " + levels);
  }
  for (const auto& [name, v] : q.fixed) line("  fixed: " + name + " = " + fmt("%g", v));

  // The run table.
  std::string head = point_heads(nf);
  head += "  runs  cells seedlings     S1     S2     S3      S %  [95 % interval]";
  if (r.alarmed) head += "  alarm";
  if (tian) head += "   TIAN η %";
  line("");
  line(q.seeds > 1 ? "per point, over its seeds (counts pooled, S % the mean of the runs, interval Wilson on the pooled counts):"
                   : "per point (interval: Wilson, 95 %):");
  line(head);
  for (int p = 0; p < d.points(); ++p) {
    const PointSummary& s = r.points[static_cast<std::size_t>(p)];
    std::string row = point_columns(d, p);
    std::snprintf(b, sizeof b, "  %4d  %5d %9d %6d %6d %6d %8.2f  [%5.2f, %6.2f]", s.completed, s.cells, s.seedlings,
                  s.s1, s.s2, s.s3, s.mean_s_pct, s.s_ci.lo, s.s_ci.hi);
    row += b;
    if (r.alarmed) row += fmt("%7.0f", s.alarmed);
    if (tian) row += fmt("%11.2f", kTian2023Table3[p]);
    line(row);
  }
  line(picks ? "a pick is one seedling: S1 not lifted, S2 torn (mass lost over the broken threshold), S3 lifted whole but "
              "still on the needles when the drop ended"
            : "S1 not picked, S2 broken plug, S3 missed the cup; S % = success over the seedlings present" +
                  std::string(tian ? "; TIAN η % is over all cells of its two trays" : ""));
  if (picks) {
    // Every figure of the picks, as HU 2022 reads them off its Figs. 16-21.
    const auto& names = responses(Study::dem_pick);
    line("");
    line("pick figures per point: mean [95 % t interval over the seeds]");
    std::string h = point_heads(nf);
    for (const auto& n : names)
      if (n.name != "success_pct") {
        std::snprintf(b, sizeof b, "  %22s", (n.name).c_str());
        h += b;
      }
    line(h);
    for (int p = 0; p < d.points(); ++p) {
      const PointSummary& s = r.points[static_cast<std::size_t>(p)];
      std::string row = point_columns(d, p);
      for (std::size_t k = 0; k < names.size(); ++k) {
        if (names[k].name == "success_pct") continue;
        const doe::MeanCi& m = s.figures[k];
        // Every pick figure is >= 0 (percentages also <= 100).
        const double hi = m.half_width ? m.mean + *m.half_width : m.mean;
        std::string cell = fmt("%.4g", m.mean) + (m.half_width ? " [" + fmt("%.3g", std::max(0.0, m.mean - *m.half_width)) + ", " +
                                                                    fmt("%.3g", names[k].unit == "%" ? std::min(100.0, hi) : hi) + "]"
                                                               : std::string());
        std::snprintf(b, sizeof b, "  %22s", cell.c_str());
        row += b;
      }
      line(row);
    }
  }

  if (r.alarmed) {
    for (const auto& run : r.runs)
      if (run.result.alarm)
        line("alarm: run " + std::to_string(run.run + 1) + " (point " + std::to_string(run.point + 1) + ", seed " +
             std::to_string(run.result.seed) + "): " + *run.result.alarm);
    line("analysis left out: " + std::to_string(r.alarmed) + " of " + std::to_string(r.runs.size()) +
         " runs stopped on an alarm (they are not averaged in; the sweep fails)");
  }

  if (r.ranges) {
    const auto& ranges = *r.ranges;
    std::size_t lmax = 0;
    for (const auto& row : ranges) lmax = std::max(lmax, row.k_sum.size());
    const int w = q.seeds > 1 ? 15 : 9;
    line("");
    line("range analysis" + std::string(tian ? " (TIAN 2023 Table 4)" : "") +
         ": K_i = sum of " + y_name + " over the points at level i, R = max K - min K" +
         (q.seeds > 1 ? ", ± the 95 % interval from the per-seed analyses" : ""));
    std::string h = "factor                             ";
    for (std::size_t i = 0; i < lmax; ++i) h += std::string(static_cast<std::size_t>(w) - 2, ' ') + "K" + std::to_string(i + 1);
    h += std::string(static_cast<std::size_t>(w) - 1, ' ') + "R  best";
    if (tian) h += "  | TIAN K1      K2      K3       R";
    line(h);
    for (std::size_t f = 0; f < nf; ++f) {
      std::snprintf(b, sizeof b, "%-35s", (letter(f) + " " + factors[f].name).c_str());
      std::string row = b;
      for (std::size_t i = 0; i < lmax; ++i)
        row += i < r.k_ci[f].size() ? pm(r.k_ci[f][i], w) : std::string(static_cast<std::size_t>(w), ' ');
      row += pm(r.range_ci[f], w) + "  " + letter(f) + std::to_string(ranges[f].best_level + 1);
      if (tian)
        row += fmt("  | %7.2f", kTian2023Table4K[f][0]) + fmt(" %7.2f", kTian2023Table4K[f][1]) +
               fmt(" %7.2f", kTian2023Table4K[f][2]) + fmt(" %7.2f", kTian2023Table4R[f]);
      line(row);
    }
    std::string order, best;
    for (int f : doe::factor_order(ranges)) order += (order.empty() ? "" : " > ") + letter(static_cast<std::size_t>(f));
    for (std::size_t f = 0; f < nf; ++f) {
      best += (best.empty() ? "" : ", ") + factors[f].name + " " +
              fmt("%g", factors[f].levels[static_cast<std::size_t>(ranges[f].best_level)]);
    }
    line("factor order by R: " + order + (tian ? "   (TIAN 2023: D > A > C > B)" : ""));
    std::string best_codes;
    for (std::size_t f = 0; f < nf; ++f) best_codes += letter(f) + std::to_string(ranges[f].best_level + 1);
    line("best levels: " + best_codes + " = " + best + (tian ? "   (TIAN 2023: A3B2C2D2)" : ""));
  }
  auto anova_lines = [&](const doe::Anova& a, const std::vector<std::string>& names, bool with_paper) {
    std::string h = "source                                    SS    df          MS          F        p  sig";
    if (with_paper) h += "  | TIAN SS      MS        F  sig";
    line(h);
    for (std::size_t f = 0; f < a.factors.size(); ++f) {
      const auto& x = a.factors[f];
      std::snprintf(b, sizeof b, "%-35s %10.4f %5d %11.4f", names[f].c_str(), x.ss, x.df, x.ms);
      std::string row = b;
      if (x.f)
        row += fmt(" %10.2f", *x.f) + fmt(" %8.4f", *x.p) + "  " + doe::significance(x.p) + std::string(3 - doe::significance(x.p).size(), ' ');
      else
        row += x.pooled_into_error ? "      (error)            " : "          -        -     ";
      if (with_paper) {
        row += fmt("  | %7.2f", kTian2023Table5SS[f]) + fmt(" %7.2f", kTian2023Table5MS[f]);
        row += kTian2023Table5F[f] > 0 ? fmt(" %8.2f", kTian2023Table5F[f]) + (f == 0 || f == 3 ? "  **" : "") : "  (error)";
      }
      line(row);
    }
    std::snprintf(b, sizeof b, "%-35s %10.4f %5d %11.4f", "error", a.ss_error, a.df_error, a.ms_error);
    line(std::string(b) + (a.residual_error ? "   (residual)" : a.df_error > 0 ? "   (the pooled factor)" : "   (none: no F)"));
    std::snprintf(b, sizeof b, "%-35s %10.4f %5d", "total", a.ss_total, a.df_total);
    line(std::string(b) + (with_paper ? std::string(53, ' ') + fmt("  | %7.2f", kTian2023Table5Total) : std::string()));
  };
  if (r.anova) {
    line("");
    const auto& a = *r.anova;
    std::string err = a.residual_error ? "the residual (" + std::to_string(a.df_error) + " df: " + (q.seeds > 1 ? "seed-to-seed scatter and interactions" : "the interactions") + ")"
                      : a.df_error > 0 ? "no residual degrees of freedom, so the factor with the smallest SS is pooled as the error, as TIAN 2023 Table 5 does with B"
                                       : "none";
    line("analysis of variance" + std::string(tian ? " (TIAN 2023 Table 5)" : "") + " over every run; error: " + err);
    std::vector<std::string> names;
    for (std::size_t f = 0; f < nf; ++f) names.push_back(letter(f) + " " + factors[f].name);
    anova_lines(a, names, tian && q.seeds == 1);
    line("p: F distribution; ** p < 0.01, * p < 0.05");
  }
  // Main effects.
  line("");
  line(q.kind == Kind::montecarlo ? "main effects: mean " + y_name + " of the runs in each quarter of a factor's range [95 % t interval over them] (runs)"
                                  : "main effects: mean " + y_name + " of the runs at each level [95 % t interval over the seeds] (runs)");
  for (std::size_t f = 0; f < nf; ++f) {
    std::string row = letter(f) + " " + factors[f].name + ":";
    for (const auto& e : r.effects[f]) {
      row += "  " + fmt("%g", e.value) + " -> ";
      if (!e.runs) {
        row += "-";
        continue;
      }
      // Percentages are in [0, 100]; forces and overlaps are not below 0.
      const bool pct = resp.unit == "%";
      const char* f4 = picks ? "%.4g" : "%.2f";
      row += fmt(f4, e.y.mean);
      if (e.y.half_width)
        row += " [" + fmt(f4, std::max(0.0, e.y.mean - *e.y.half_width)) + ", " +
               fmt(f4, pct ? std::min(100.0, e.y.mean + *e.y.half_width) : e.y.mean + *e.y.half_width) + "]";
      row += " (" + std::to_string(e.runs) + ")";
    }
    line(row);
    if (f < r.single_anova.size() && r.single_anova[f]) {
      const auto& a = *r.single_anova[f];
      const auto& x = a.factors.front();
      if (x.f)
        line("    ANOVA, seeds as blocks: F(" + std::to_string(x.df) + ", " + std::to_string(a.df_error) + ") = " + fmt("%.2f", *x.f) +
             ", p " + (*x.p < 1e-4 ? std::string("< 0.0001") : "= " + fmt("%.4f", *x.p)) + " " + doe::significance(x.p));
      else
        line("    ANOVA: no F with one seed (use --seeds 2 or more)");
    }
  }
  if (q.seeds == 1 && q.kind != Kind::montecarlo) line("intervals on K, R and the main effects need --seeds 2 or more");
  return o;
}

std::vector<std::pair<std::string, std::string>> effect_svgs(const Report& r) {
  std::vector<std::pair<std::string, std::string>> out;
  const auto& factors = r.design.request.factors;
  for (std::size_t f = 0; f < factors.size(); ++f) {
    const Response& resp = response(r.design.request.study, r.design.request.response);
    Series mean;
    mean.label = "mean " + resp.name;
    mean.colour = "#1f77b4";
    Series dots = mean;
    dots.label = "95 % interval";
    dots.markers = true;
    for (const auto& e : r.effects[f]) {
      if (!e.runs) continue;
      mean.points.emplace_back(e.value, e.y.mean);
      dots.points.emplace_back(e.value, e.y.mean);
      const double h = e.y.half_width.value_or(0.0);
      dots.y_err.emplace_back(e.y.mean - h, e.y.mean + h);
    }
    Panel panel;
    panel.y_label = resp.name == "success_pct" ? std::string("success S (%)")
                                               : resp.name + (resp.unit.empty() ? "" : " (" + resp.unit + ")");
    panel.series = {mean, dots};
    const std::string u = unit_of(factors[f].name);
    Chart chart;
    chart.title = "main effect of " + factors[f].name + " (sweep " + r.design.digest() + ", " + to_string(r.design.request.kind) + ")";
    chart.x_label = factors[f].name + (u.empty() ? "" : " (" + u + ")");
    chart.panels = {panel};
    out.emplace_back(factors[f].name, render_svg(chart));
  }
  return out;
}

namespace {
std::string svg_path(const std::string& dir, const std::string& factor) {
  return (std::filesystem::path(dir) / ("main-effect-" + factor + ".svg")).string();
}
}  // namespace

void check_outputs(const std::string& json_file, const std::string& csv_file, const std::string& svg_dir) {
  if (!json_file.empty()) check_writable(json_file);
  if (!csv_file.empty()) check_writable(csv_file);
  if (!svg_dir.empty()) {
    if (!std::filesystem::is_directory(svg_dir)) throw WriteError(svg_dir + ": cannot write: not a folder");
    check_writable(svg_path(svg_dir, "check"));
  }
}

void write_outputs(const Report& r, const std::string& json_file, const std::string& csv_file,
                   const std::string& svg_dir) {
  if (!json_file.empty()) write_file_atomic(json_file, to_json(r).dump(2) + "\n");
  if (!csv_file.empty()) write_file_atomic(csv_file, to_csv(r));
  if (!svg_dir.empty())
    for (const auto& [name, svg] : effect_svgs(r)) write_file_atomic(svg_path(svg_dir, name), svg);
}

}  // namespace rowfeed::tools::sweep
