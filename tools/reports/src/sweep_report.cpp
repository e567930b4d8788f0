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
    p.s_by_replicate.push_back(run.result.success_pct);
  }
  for (auto& p : r.points) {
    if (p.completed > 0) p.mean_s_pct = doe::mean_ci95(p.s_by_replicate).mean;
    const stats::Interval ci = stats::wilson(p.seedlings - p.s1 - p.s2 - p.s3, p.seedlings);
    p.s_ci = {100 * ci.lo, 100 * ci.hi};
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
      obs[static_cast<std::size_t>(b)].push_back(run.result.success_pct);
      sum[static_cast<std::size_t>(b)][static_cast<std::size_t>(run.replicate)] += run.result.success_pct;
      ++got[static_cast<std::size_t>(b)][static_cast<std::size_t>(run.replicate)];
    }
    for (int b = 0; b < bins; ++b) {
      const auto k = static_cast<std::size_t>(b);
      LevelEffect e;
      e.value = fac.uniform ? fac.lo + (fac.hi - fac.lo) * (b + 0.5) / bins : fac.levels[k];
      e.runs = static_cast<int>(obs[k].size());
      e.s_pct = doe::mean_ci95(obs[k]);
      if (!fac.uniform) {
        std::vector<double> per_seed;
        for (int s = 0; s < seeds_n; ++s)
          if (got[k][static_cast<std::size_t>(s)] == points_at[k] && points_at[k] > 0)
            per_seed.push_back(sum[k][static_cast<std::size_t>(s)] / points_at[k]);
        e.s_pct.half_width = static_cast<int>(per_seed.size()) == seeds_n ? doe::mean_ci95(per_seed).half_width : std::nullopt;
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
    for (const auto& p : r.points) means.push_back(p.mean_s_pct);
    r.ranges = doe::range_analysis(d.levels, counts, means);
    // ANOVA over every run (the point's levels repeated per seed): one seed is TIAN 2023's
    // method; with more, the residual holds the seed-to-seed scatter.
    doe::LevelTable table;
    std::vector<double> y;
    for (const auto& run : r.runs) {
      table.push_back(d.levels[static_cast<std::size_t>(run.point)]);
      y.push_back(run.result.success_pct);
    }
    r.anova = doe::anova(table, counts, y);
    // Intervals of K and R: the analysis of each seed alone, its spread around the figures.
    r.k_ci.resize(nf);
    r.range_ci.resize(nf);
    std::vector<std::vector<std::vector<double>>> k_seed(nf);
    std::vector<std::vector<double>> r_seed(nf);
    for (int s = 0; s < seeds && seeds > 1; ++s) {
      std::vector<double> ys;
      for (const auto& p : r.points) ys.push_back(p.s_by_replicate[static_cast<std::size_t>(s)]);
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
  if (d.request.kind == Kind::single) {
    for (std::size_t f = 0; f < nf; ++f) {
      doe::LevelTable table;
      std::vector<double> y;
      for (const auto& run : r.runs) {
        const int lv = d.levels[static_cast<std::size_t>(run.point)][f];
        if (lv < 0) continue;
        table.push_back({lv});
        y.push_back(run.result.success_pct);
      }
      r.single_anova.push_back(doe::anova(table, {static_cast<int>(d.request.factors[f].levels.size())}, y));
    }
  }
  return r;
}

nlohmann::json to_json(const Report& r) {
  const Design& d = r.design;
  const auto& factors = d.request.factors;
  nlohmann::json j = {{"design", d.identity()}, {"digest", d.digest()}, {"response", "success_pct"},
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
                      {"success_pct", s.mean_s_pct}, {"success_ci95_pct", {s.s_ci.lo, s.s_ci.hi}}});
  }
  j["points"] = points;
  nlohmann::json effects = nlohmann::json::array();
  for (std::size_t f = 0; f < factors.size(); ++f) {
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& e : r.effects[f])
      levels.push_back({{"value", e.value}, {"runs", e.runs}, {"success_pct", e.runs ? nlohmann::json(e.s_pct.mean) : nlohmann::json(nullptr)},
                        {"ci95_half_width", opt_json(e.s_pct.half_width)}});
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
      if (r.single_anova[f]) s.push_back(anova_json(*r.single_anova[f], {factors[f].name}));
    j["single_factor_anova"] = s;
  }
  return j;
}

std::string to_csv(const Report& r) {
  const auto& factors = r.design.request.factors;
  std::string out = "run,point,replicate,seed";
  for (const auto& f : factors) out += "," + f.name;
  out += ",cells,seedlings,s1,s2,s3,success_pct,late_cycles,alarm\n";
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
  const char* what = q.kind == Kind::l9           ? "orthogonal test L9(3^4) (TIAN 2023 Tables 3-5)"
                     : q.kind == Kind::factorial  ? "full factorial"
                     : q.kind == Kind::single     ? "one factor at a time (TIAN 2023 Fig. 11 style)"
                                                  : "Monte-Carlo, uniform draws";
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
  std::string head = "point";
  for (std::size_t f = 0; f < nf; ++f) head += std::string(8 - 1, ' ') + letter(f);
  head += "  runs  cells seedlings     S1     S2     S3      S %  [95 % interval]";
  if (r.alarmed) head += "  alarm";
  if (tian) head += "   TIAN η %";
  line("");
  line(q.seeds > 1 ? "per point, over its seeds (counts pooled, S % the mean of the runs, interval Wilson on the pooled counts):"
                   : "per point (interval: Wilson, 95 %):");
  line(head);
  for (int p = 0; p < d.points(); ++p) {
    const PointSummary& s = r.points[static_cast<std::size_t>(p)];
    std::string row = fmt("%5.0f", p + 1.0);
    for (std::size_t f = 0; f < nf; ++f) {
      const auto& v = d.values[static_cast<std::size_t>(p)][f];
      row += v ? fmt("%8.4g", *v) : std::string("       -");
    }
    std::snprintf(b, sizeof b, "  %4d  %5d %9d %6d %6d %6d %8.2f  [%5.2f, %6.2f]", s.completed, s.cells, s.seedlings,
                  s.s1, s.s2, s.s3, s.mean_s_pct, s.s_ci.lo, s.s_ci.hi);
    row += b;
    if (r.alarmed) row += fmt("%7.0f", s.alarmed);
    if (tian) row += fmt("%11.2f", kTian2023Table3[p]);
    line(row);
  }
  line("S1 not picked, S2 broken plug, S3 missed the cup; S % = success over the seedlings present" +
       std::string(tian ? "; TIAN η % is over all cells of its two trays" : ""));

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
         ": K_i = sum of S % over the points at level i, R = max K - min K" +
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
  line(q.kind == Kind::montecarlo ? "main effects: mean S % of the runs in each quarter of a factor's range [95 % t interval over them] (runs)"
                                  : "main effects: mean S % of the runs at each level [95 % t interval over the seeds] (runs)");
  for (std::size_t f = 0; f < nf; ++f) {
    std::string row = letter(f) + " " + factors[f].name + ":";
    for (const auto& e : r.effects[f]) {
      row += "  " + fmt("%g", e.value) + " -> ";
      if (!e.runs) {
        row += "-";
        continue;
      }
      row += fmt("%.2f", e.s_pct.mean);
      if (e.s_pct.half_width)
        row += " [" + fmt("%.2f", std::max(0.0, e.s_pct.mean - *e.s_pct.half_width)) + ", " +
               fmt("%.2f", std::min(100.0, e.s_pct.mean + *e.s_pct.half_width)) + "]";  // S % is in [0, 100]
      row += " (" + std::to_string(e.runs) + ")";
    }
    line(row);
    if (f < r.single_anova.size() && r.single_anova[f]) {
      const auto& a = *r.single_anova[f];
      const auto& x = a.factors.front();
      if (x.f)
        line("    one-way ANOVA: F(" + std::to_string(x.df) + ", " + std::to_string(a.df_error) + ") = " + fmt("%.2f", *x.f) +
             ", p " + (*x.p < 1e-4 ? std::string("< 0.0001") : "= " + fmt("%.4f", *x.p)) + " " + doe::significance(x.p));
      else
        line("    one-way ANOVA: no F with one seed (use --seeds 2 or more)");
    }
  }
  if (q.seeds == 1 && q.kind != Kind::montecarlo) line("intervals on K, R and the main effects need --seeds 2 or more");
  return o;
}

std::vector<std::pair<std::string, std::string>> effect_svgs(const Report& r) {
  std::vector<std::pair<std::string, std::string>> out;
  const auto& factors = r.design.request.factors;
  for (std::size_t f = 0; f < factors.size(); ++f) {
    Series mean;
    mean.label = "mean S %";
    mean.colour = "#1f77b4";
    Series dots = mean;
    dots.label = "95 % interval";
    dots.markers = true;
    for (const auto& e : r.effects[f]) {
      if (!e.runs) continue;
      mean.points.emplace_back(e.value, e.s_pct.mean);
      dots.points.emplace_back(e.value, e.s_pct.mean);
      const double h = e.s_pct.half_width.value_or(0.0);
      dots.y_err.emplace_back(e.s_pct.mean - h, e.s_pct.mean + h);
    }
    Panel panel;
    panel.y_label = "success S (%)";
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
