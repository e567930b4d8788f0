// `rowfeed plot`: SVG pictures of simulated runs: needle tip and tip gap over a cycle (the
// counterpart of seed 000 Figs. 7-8), a timing diagram of one cycle, rates against picks per
// minute (seed 000 Table 7), and the tray map of one test.
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "cycle_run.hpp"
#include "plant/claw.hpp"
#include "plot_svg.hpp"
#include "stepper_feeder.hpp"

namespace rowfeed::tools {

namespace {

struct PlotOptions {
  CommonOptions common;
  std::string kind, out, from;
  int tray_cells = 72, trays = 1;
  std::uint64_t seed = 1;
  std::vector<double> rates{16, 20, 24};
  double rate = 0;  ///< needle, timing, traymap: 0 = the recipe's (traymap: 20)
};

struct CycleSample {
  double t_s;
  std::string step;
  double h_mm, v_mm, s_mm, rod_mm, tip_z_mm, tip_gap_mm;
};

/// One row (row 0 of the first tray) scan by scan, times from the row's start (TO_ROW).
std::vector<CycleSample> one_cycle(const PlotOptions& o) {
  FeederSimOptions so;
  so.tray_cells = o.tray_cells;
  so.seed = o.seed;
  so.rate_per_min = o.rate;
  FeederSim sim(o.common, so);
  sim.program->start();
  std::vector<CycleSample> out;
  double t0 = -1;
  while (sim.program->counters().rows < 1 && hal::to_seconds(sim.last_scan_time()) < 120.0 &&
         !sim.rig.alarms.any_active()) {
    sim.scan();
    const std::string& step = sim.program->chain().active_name();
    if (t0 < 0 && step == "TO_ROW") t0 = hal::to_seconds(sim.last_scan_time());
    if (t0 < 0) continue;
    const auto& st = sim.rig.backend->state();
    out.push_back({hal::to_seconds(sim.last_scan_time()) - t0, step, st.horizontal.position_mm,
                   st.vertical.position_mm, st.spread.position_mm, st.rod.rod_mm, st.claw.tip_z_mm,
                   st.claw.tip_gap_mm});
  }
  if (auto a = sim.rig.alarms.first_active()) throw rowfeed::ConfigError("plot: the run raised " + a->name);
  return out;
}

Series series(const std::vector<CycleSample>& c, double CycleSample::*field, std::string label, std::string colour,
              int every = 5) {
  Series s{std::move(label), std::move(colour), {}, false, false};
  for (std::size_t i = 0; i < c.size(); i += static_cast<std::size_t>(every)) s.points.emplace_back(c[i].t_s, c[i].*field);
  return s;
}

std::string needle_svg(const PlotOptions& o) {
  const auto c = one_cycle(o);
  Chart ch;
  ch.title = "Needle tips over one cycle (" + std::to_string(o.tray_cells) + "-cell tray, row 0)";
  ch.x_label = "time from the start of the cycle (s)";
  Panel z;
  z.y_label = "tip height above tray top (mm)";
  z.series.push_back(series(c, &CycleSample::tip_z_mm, "needle tips", "#1f77b4"));
  z.refs.push_back({0.0, "tray top", "#555"});
  Panel g;
  g.y_label = "tip distance (mm)";
  g.series.push_back(series(c, &CycleSample::tip_gap_mm, "this claw (seed 001)", "#d62728"));
  Series paper{"seed 000 claw, same stroke", "#2ca02c", {}, true, false};
  for (std::size_t i = 0; i < c.size(); i += 5)
    paper.points.emplace_back(c[i].t_s, plant::seed000::finger_tip_distance_mm(c[i].rod_mm));
  g.series.push_back(paper);
  g.refs.push_back({23.91, "23.91 mm open", "#2ca02c"});
  g.refs.push_back({7.15, "7.15 mm closed", "#2ca02c"});
  Panel r;
  r.y_label = "push rod stroke (mm)";
  r.height_px = 150;
  r.series.push_back(series(c, &CycleSample::rod_mm, "push rod", "#9467bd"));
  ch.panels = {z, g, r};
  return render_svg(ch);
}

std::string timing_svg(const PlotOptions& o) {
  const auto c = one_cycle(o);
  Chart ch;
  ch.title = "Timing of one cycle: steps and axis motions (" + std::to_string(o.tray_cells) + "-cell tray)";
  ch.x_label = "time from the start of the cycle (s)";
  Panel steps;
  steps.y_label = "step";
  static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  std::map<std::string, int> lane;
  for (std::size_t i = 0; i < c.size();) {
    std::size_t j = i;
    while (j < c.size() && c[j].step == c[i].step) ++j;
    if (!lane.count(c[i].step)) {
      lane[c[i].step] = static_cast<int>(steps.lanes.size());
      steps.lanes.push_back(c[i].step);
    }
    const double t1 = j < c.size() ? c[j].t_s : c.back().t_s + 0.001;
    char txt[32];
    std::snprintf(txt, sizeof txt, "%.0f ms", (t1 - c[i].t_s) * 1000);
    steps.bars.push_back({lane[c[i].step], c[i].t_s, t1, palette[lane[c[i].step] % 10], txt});
    i = j;
  }
  steps.height_px = 22.0 * static_cast<double>(steps.lanes.size());
  auto axis_panel = [&](double CycleSample::*field, const char* label, const char* colour) {
    Panel p;
    p.y_label = label;
    p.height_px = 110;
    p.series.push_back(series(c, field, "", colour));
    return p;
  };
  ch.panels = {steps, axis_panel(&CycleSample::h_mm, "horizontal (mm)", "#1f77b4"),
               axis_panel(&CycleSample::v_mm, "vertical, + down (mm)", "#ff7f0e"),
               axis_panel(&CycleSample::s_mm, "spreading (mm)", "#2ca02c"),
               axis_panel(&CycleSample::rod_mm, "push rod (mm)", "#9467bd")};
  return render_svg(ch);
}

nlohmann::json load_or_run(const PlotOptions& o, const std::vector<double>& rates) {
  if (!o.from.empty()) return rowfeed::load_json_file(o.from);
  nlohmann::json j = {{"tray", o.tray_cells}, {"trays", o.trays}, {"rates", nlohmann::json::array()}};
  CycleTestOptions t;
  t.tray_cells = o.tray_cells;
  t.trays = o.trays;
  t.seed = o.seed;
  for (double rate : rates) {
    const RateResult r = run_cycle_test(o.common, t, rate);
    nlohmann::json cells = nlohmann::json::array();
    for (const auto& cell : r.cells_detail)
      cells.push_back({{"tray", cell.tray}, {"row", cell.row}, {"column", cell.column},
                       {"fate", plant::to_string(cell.fate)}});
    j["rates"].push_back({{"rate_per_min", rate}, {"seedlings", r.seedlings}, {"pick_failures", r.pick_failures},
                          {"broken", r.broken}, {"drop_failures", r.drop_failures},
                          {"success_pct", r.success_pct}, {"cells_detail", cells}});
  }
  return j;
}

std::string rates_svg(const PlotOptions& o) {
  const auto j = load_or_run(o, o.rates);
  Chart ch;
  ch.title = "Success, broken and drop-failure rates against picking rate";
  ch.x_label = "picking rate (rows per minute)";
  Panel s, f;
  s.y_label = "success (% of seedlings)";
  f.y_label = "failures (% of seedlings)";
  Series ok{"simulated", "#2ca02c", {}, false, false}, okp{"seed 000 Table 7", "#2ca02c", {}, true, true};
  Series br{"broken (S2)", "#d62728", {}, false, false}, dr{"missed cup (S3)", "#9467bd", {}, false, false},
      np{"not picked (S1)", "#ff7f0e", {}, false, false};
  for (const auto& r : j.at("rates")) {
    const double x = r.at("rate_per_min").get<double>(), n = std::max(1, r.at("seedlings").get<int>());
    ok.points.emplace_back(x, r.at("success_pct").get<double>());
    br.points.emplace_back(x, 100.0 * r.at("broken").get<int>() / n);
    dr.points.emplace_back(x, 100.0 * r.at("drop_failures").get<int>() / n);
    np.points.emplace_back(x, 100.0 * r.at("pick_failures").get<int>() / n);
  }
  if (j.value("tray", 72) == 72) {
    // seed 000 Table 7, 72-cell cucumber, 2 trays per rate: seedlings, S1, S2, S3.
    const double paper[][5] = {{16, 138, 0, 1, 0}, {20, 140, 1, 0, 2}, {24, 141, 1, 0, 4}};
    Series brp{"", "#d62728", {}, true, true}, drp{"", "#9467bd", {}, true, true}, npp{"", "#ff7f0e", {}, true, true};
    for (const auto& p : paper) {
      okp.points.emplace_back(p[0], 100.0 * (p[1] - p[2] - p[3] - p[4]) / p[1]);
      npp.points.emplace_back(p[0], 100.0 * p[2] / p[1]);
      brp.points.emplace_back(p[0], 100.0 * p[3] / p[1]);
      drp.points.emplace_back(p[0], 100.0 * p[4] / p[1]);
    }
    s.series = {ok, okp};
    f.series = {np, br, dr, npp, brp, drp};
    f.series.push_back({"hollow: seed 000 Table 7", "#555", {}, true, true});
  } else {
    s.series = {ok};
    f.series = {np, br, dr};
  }
  // Filled markers on the simulated points.
  s.series.push_back({"", ok.colour, ok.points, false, true});
  for (const Series* x : {&np, &br, &dr}) f.series.push_back({"", x->colour, x->points, false, true});
  ch.panels = {s, f};
  return render_svg(ch);
}

std::string traymap_svg(const PlotOptions& o) {
  const double rate = o.rate > 0 ? o.rate : 20.0;
  const auto j = load_or_run(o, {rate});
  const nlohmann::json* run = nullptr;
  for (const auto& r : j.at("rates"))
    if (!run || (o.rate > 0 && std::abs(r.at("rate_per_min").get<double>() - o.rate) < 1e-9)) run = &r;
  if (!run || !run->contains("cells_detail")) throw rowfeed::ConfigError("plot traymap: no cells_detail in the data");
  int rows = 0, cols = 0, trays = 0;
  for (const auto& c : run->at("cells_detail")) {
    rows = std::max(rows, c.at("row").get<int>() + 1);
    cols = std::max(cols, c.at("column").get<int>() + 1);
    trays = std::max(trays, c.at("tray").get<int>() + 1);
  }
  static const std::map<std::string, std::string> colour = {
      {"success", "#4caf50"}, {"not_picked", "#ff9800"}, {"broken", "#e53935"},
      {"missed_cup", "#8e44ad"}, {"empty", "#ffffff"},   {"pending", "#bdbdbd"}};
  std::vector<std::vector<std::string>> blocks(static_cast<std::size_t>(trays),
                                               std::vector<std::string>(static_cast<std::size_t>(rows * cols), "#fff"));
  std::vector<std::string> titles;
  for (int t = 0; t < trays; ++t) titles.push_back("tray " + std::to_string(t + 1));
  for (const auto& c : run->at("cells_detail")) {
    const auto it = colour.find(c.at("fate").get<std::string>());
    blocks[c.at("tray").get<std::size_t>()][static_cast<std::size_t>(c.at("row").get<int>() * cols +
                                                                     c.at("column").get<int>())] =
        it == colour.end() ? "#000" : it->second;
  }
  char title[120];
  std::snprintf(title, sizeof title, "Tray map at %.0f rows/min: each cell by fate", run->at("rate_per_min").get<double>());
  return render_grid_svg(title, titles, rows, cols, blocks,
                         {{"#4caf50", "success"}, {"#ff9800", "not picked (S1)"}, {"#e53935", "broken (S2)"},
                          {"#8e44ad", "missed cup (S3)"}, {"#ffffff", "empty cell"}});
}

}  // namespace

std::string make_plot(const CommonOptions& common, const std::string& kind, const std::string& from, int tray_cells,
                      int trays, std::uint64_t seed, const std::vector<double>& rates, double rate) {
  PlotOptions o;
  o.common = common;
  o.kind = kind;
  o.from = from;
  o.tray_cells = tray_cells;
  o.trays = trays;
  o.seed = seed;
  if (!rates.empty()) o.rates = rates;
  o.rate = rate;
  if (kind == "needle") return needle_svg(o);
  if (kind == "timing") return timing_svg(o);
  if (kind == "rates") return rates_svg(o);
  if (kind == "traymap") return traymap_svg(o);
  throw rowfeed::ConfigError("plot: unknown kind '" + kind + "' (needle, timing, rates, traymap)");
}

void register_plot(CLI::App& app) {
  auto o = std::make_shared<PlotOptions>();
  auto* cmd = app.add_subcommand("plot", "draw SVG pictures: needle, timing, rates, traymap");
  add_common_options(*cmd, o->common);
  cmd->add_option("--kind", o->kind, "needle | timing | rates | traymap")
      ->required()
      ->check(CLI::IsMember({"needle", "timing", "rates", "traymap"}));
  cmd->add_option("--out", o->out, "SVG file to write")->required();
  cmd->add_option("--from", o->from, "rates, traymap: read a `cycletest --json` file instead of running");
  cmd->add_option("--tray", o->tray_cells, "tray type: 72, 105 or 128")
      ->capture_default_str()
      ->check(CLI::IsMember({72, 105, 128}));
  cmd->add_option("--trays", o->trays, "rates, traymap: trays per rate")->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed")->capture_default_str();
  cmd->add_option("--rates", o->rates, "rates: picks per minute")->delimiter(',')->capture_default_str();
  cmd->add_option("--rate", o->rate, "needle, timing, traymap: picks per minute (default: recipe's; traymap 20)");
  cmd->callback([o] {
    apply_log_level(o->common.log_level);
    const std::string svg = make_plot(o->common, o->kind, o->from, o->tray_cells, o->trays, o->seed, o->rates, o->rate);
    std::ofstream f(o->out);
    if (!f) throw rowfeed::ConfigError("plot: cannot write '" + o->out + "'");
    f << svg;
    std::printf("plot %s: wrote %s\n", o->kind.c_str(), o->out.c_str());
  });
}

}  // namespace rowfeed::tools
