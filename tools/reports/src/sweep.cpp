#include "tools/reports/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "common/config_error.hpp"
#include "common/nearest.hpp"
#include "plant/dem/params.hpp"
#include "plant/dem/pick.hpp"
#include "plant/seedlings.hpp"
#include "rig/feeder_run.hpp"

namespace rowfeed::tools::sweep {

namespace {

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

std::uint64_t fnv1a(const std::string& text, std::uint64_t h = 0xcbf29ce484222325ull) {
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string hex16(std::uint64_t v) {
  char b[20];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

using Edit = std::function<void(RunSetup&, double)>;

Edit recipe_edit(void (*f)(sequences::Recipe&, double)) {
  return [f](RunSetup& s, double v) { s.recipe_edits.push_back([f, v](sequences::Recipe& r) { f(r, v); }); };
}

// A key of config/plant_models.json's analytic_plug block; the plug model's own reader checks
// it again when the run builds its plug.
Edit analytic_plug_key(const char* key) {
  return [key](RunSetup& s, double v) { s.config.plug_source.models["analytic_plug"][key] = v; };
}

std::vector<Parameter> make_parameters() {
  using R = sequences::Recipe;
  std::vector<Parameter> p;
  p.push_back({"tray.cells", "cells", 72, 128, {72, 105, 128},
               "tray type (the recipe recipes/tray<N>.json with it; a pick: the cell's shape)",
               [](RunSetup& s, double v) { s.test.tray_cells = static_cast<int>(v); }, true, true});
  p.push_back({"run.rate_per_min", "/min", 0.5, 120, {}, "picks (rows) per minute",
               [](RunSetup& s, double v) { s.rate_per_min = v; }});
  p.push_back({"recipe.insertion_depth_mm", "mm", 20, 45, {},
               "needle insertion depth aimed at; the clamp start moves with it, so the push rod's stroke stays "
               "the recipe's (the arm lowers further, as TIAN 2023's fixed-stroke rod is set)",
               recipe_edit([](R& r, double v) {
                 r.clamp_start_mm += v - r.insertion_depth_mm;
                 r.insertion_depth_mm = v;
               })});
  p.push_back({"recipe.clamp_start_mm", "mm", -20, 30, {},
               "tip depth where the needles start to close (HU 2022's C_i); the stroke changes with it",
               recipe_edit([](R& r, double v) { r.clamp_start_mm = v; })});
  p.push_back({"recipe.grip_dwell_s", "s", 0, 5, {}, "needles closed before lifting",
               recipe_edit([](R& r, double v) { r.grip_dwell_s = v; })});
  p.push_back({"recipe.drop_dwell_s", "s", 0, 5, {}, "needles open before gathering",
               recipe_edit([](R& r, double v) { r.drop_dwell_s = v; })});
  auto pop = [&p](const char* name, const char* unit, double lo, double hi, const char* about,
                  double plant::SeedlingPopulation::*field) {
    p.push_back({name, unit, lo, hi, {}, about,
                 [field](RunSetup& s, double v) { s.config.seedlings.population.*field = v; }});
  };
  using P = plant::SeedlingPopulation;
  pop("seedlings.moisture_mean_pct", "%", 5, 90, "substrate moisture, mean of the batch", &P::moisture_mean_pct);
  pop("seedlings.moisture_sd_pct", "%", 0, 30, "tray-to-tray moisture spread (sd)", &P::moisture_sd_pct);
  pop("seedlings.height_mean_mm", "mm", 5, 200, "seedling (shoot) height, mean", &P::height_mean_mm);
  pop("seedlings.height_sd_mm", "mm", 0, 50, "seedling height spread (sd)", &P::height_sd_mm);
  pop("seedlings.root_binding_sd", "", 0, 1, "root binding spread (sd, 1 = nominal)", &P::root_binding_sd);
  pop("seedlings.poor_root_fraction", "", 0, 1, "share of poorly rooted plugs", &P::poor_root_fraction);
  pop("seedlings.empty_fraction", "", 0, 1, "share of empty cells", &P::empty_fraction);
  pop("seedlings.offset_sd_mm", "mm", 0, 20, "stem off the cell centre (sd)", &P::offset_sd_mm);
  auto drop = [&p](const char* name, const char* unit, double lo, double hi, const char* about,
                   double plant::DropParams::*field) {
    p.push_back({name, unit, lo, hi, {}, about, [field](RunSetup& s, double v) { s.config.seedlings.drop.*field = v; }});
  };
  using D = plant::DropParams;
  drop("drop.grip_frequency_hz", "Hz", 0.5, 50, "pendulum frequency of a plug on the needles", &D::grip_frequency_hz);
  drop("drop.damping_ratio", "", 0, 2, "damping ratio of that pendulum", &D::damping_ratio);
  drop("drop.swing_length_mm", "mm", 1, 200, "grip point to the plug's centre of mass", &D::swing_length_mm);
  drop("drop.leaf_stiffness_n_per_mm", "N/mm", 0, 1, "interlocked leaves as a spring", &D::leaf_stiffness_n_per_mm);
  drop("drop.release_scatter_per_mm", "per mm", 0, 1, "landing scatter per mm of fall",
       &D::release_scatter_per_mm);
  auto plug = [&p](const char* name, const char* key, const char* unit, double lo, double hi, const char* about) {
    p.push_back({name, unit, lo, hi, {}, about, analytic_plug_key(key)});
  };
  plug("plug.friction", "friction", "", 0.05, 2, "needle-plug friction coefficient (analytic plug)");
  plug("plug.pull_out_mean_n", "pull_out_mean_n", "N", 0.1, 20, "mean pull-out force (analytic plug)");
  plug("plug.crush_deformation_mm", "crush_deformation_mm", "mm", 1, 40, "deformation that crushes a plug (analytic plug)");
  plug("plug.best_moisture_pct", "best_moisture_pct", "%", 5, 90, "moisture of the strongest plug (analytic plug)");
  plug("plug.moisture_width_pct", "moisture_width_pct", "%", 1, 100, "how fast strength falls off it (analytic plug)");

  // A pick's conditions (the pick study). Ranges: hu2022_path's own checks (depth 5-60 mm,
  // clamp start above the depth), the moisture of the DEM's law.
  auto pick = [&p](const char* name, const char* unit, double lo, double hi, const char* about,
                   double PickConditions::*field) {
    p.push_back({name, unit, lo, hi, {}, about, [field](RunSetup& s, double v) { s.pick.*field = v; }, false, true});
  };
  using C = PickConditions;
  pick("pick.depth_mm", "mm", 5, 60, "needle tip depth below the plug surface (HU 2022: 32/34/36)", &C::depth_mm);
  pick("pick.clamp_start_mm", "mm", -20, 40, "tip depth where the needles start to close (HU 2022: 2/4/6)",
       &C::clamp_start_mm);
  pick("pick.speed_mm_s", "mm/s", 20, 1000, "needle entry speed (HU 2022: 280 mean)", &C::speed_mm_s);
  pick("pick.moisture_pct", "%", 5, 90, "the plug's substrate moisture", &C::moisture_pct);
  pick("pick.root_binding", "", 0, 3, "root binding of the plug (1 = nominal)", &C::root_binding);
  pick("pick.height_mm", "mm", 5, 200, "seedling (shoot) height", &C::height_mm);

  // DemParams keys (plant/dem/params.hpp, ranges as its reader's): the pick study's plug, and
  // the cycle test's with --plug dem.
  auto dem = [&p](const char* name, std::vector<const char*> path, const char* unit, double lo, double hi,
                  const char* about, bool integer = false) {
    p.push_back({name, unit, lo, hi, {}, about,
                 [path, integer](RunSetup& s, double v) {
                   nlohmann::json* at = &s.dem_params;
                   for (const char* key : path) at = &(*at)[key];
                   *at = integer ? nlohmann::json(static_cast<long long>(v)) : nlohmann::json(v);
                 },
                 true, true, integer});
  };
  dem("dem.target_particles", {"target_particles"}, "", 10, 200000, "particles a settled cell holds (resolution)", true);
  dem("dem.dt_fraction_of_rayleigh", {"dt_fraction_of_rayleigh"}, "", 0.001, 0.5, "time step / Rayleigh time");
  dem("dem.rotational_inertia_scale", {"rotational_inertia_scale"}, "", 1, 100, "spin inertia scaling");
  dem("dem.cohesion_j_m3", {"particle_particle", "cohesion_j_m3"}, "J/m^3", 0, 1e8, "particle-particle SJKR cohesion");
  dem("dem.particle_friction", {"particle_particle", "friction"}, "", 0, 5, "particle-particle friction (HU 2022 Table 6: 0.65)");
  dem("dem.needle_friction", {"particle_needle", "friction"}, "", 0, 5, "particle-needle friction (HU 2022 Table 6: 0.397)");
  dem("dem.cell_friction", {"particle_cell", "friction"}, "", 0, 5, "particle-cell wall friction (HU 2022 Table 6: 0.441)");
  dem("dem.particle_shear_modulus_pa", {"particle", "shear_modulus_pa"}, "Pa", 1e3, 1e12,
      "plug particle shear modulus (HU 2022 Table 6: 1.597e6)");
  dem("dem.wall_pull_off_n", {"wall_pull_off_n"}, "N", 0, 10, "roots stuck to the cell wall: pull-off per contact");
  dem("dem.wall_pull_off_root_free_fraction", {"wall_pull_off_root_free_fraction"}, "", 0, 1,
      "part of the wall pull-off that does not scale with the root binding");
  dem("dem.approach_clearance_mm", {"approach_clearance_mm"}, "mm", 0, 20,
      "needles start this far above the highest particle top (0: at the path's first pose)");
  dem("dem.bond_probability", {"bond_probability"}, "", 0, 1, "root bonds made in the densest root zone");
  dem("dem.bond_tensile_pa", {"bond_tensile_pa"}, "Pa", 0, 1e9, "root bond tensile strength");
  dem("dem.bond_shear_pa", {"bond_shear_pa"}, "Pa", 0, 1e9, "root bond shear strength");
  dem("dem.bond_modulus_pa", {"bond_modulus_pa"}, "Pa", 1, 1e10, "root bond stiffness per area times length");
  dem("dem.moisture_optimum_pct", {"moisture_optimum_pct"}, "%", 0, 100, "moisture of the strongest cohesion");
  // The hysteretic contact law's constants (a factor of either selects that law; the
  // config/dem_plastic.json calibration: k1 2, k2/k1 3 with dem.bond_modulus_pa 7e6).
  auto hys = [&p](const char* name, const char* key, double lo, double hi, const char* about) {
    p.push_back({name, "", lo, hi, {}, about,
                 [key](RunSetup& s, double v) {
                   s.dem_params["contact_law"] = "hysteretic";
                   s.dem_params["hysteretic"][key] = v;
                 },
                 true, true, false});
  };
  hys("dem.hysteretic_k1_factor", "k1_factor", 1e-4, 1e3,
      "hysteretic law (selects it): loading stiffness k1 / (E* R*) (config/dem_plastic.json: 2)");
  hys("dem.hysteretic_k2_over_k1", "k2_over_k1", 1, 1e4,
      "hysteretic law (selects it): unloading / loading stiffness (config/dem_plastic.json: 3)");
  return p;
}

}  // namespace

std::string Parameter::check(double value) const {
  const std::string u = unit.empty() ? "" : " " + unit;
  if (!std::isfinite(value)) return name + ": " + num(value) + " is not a finite number";
  if (!allowed.empty()) {
    if (std::find(allowed.begin(), allowed.end(), value) != allowed.end()) return {};
    std::string list;
    for (double a : allowed) list += (list.empty() ? "" : ", ") + num(a);
    return name + ": " + num(value) + " is not one of " + list + u;
  }
  if (value < min || value > max) return name + ": " + num(value) + " not in [" + num(min) + ", " + num(max) + "]" + u;
  if (integer && value != std::floor(value)) return name + ": " + num(value) + " is not a whole number";
  return {};
}

const char* to_string(Study s) { return s == Study::dem_pick ? "pick" : "cycletest"; }

Study parse_study(const std::string& text) {
  if (text == "cycletest") return Study::cycle_test;
  if (text == "pick") return Study::dem_pick;
  throw ConfigError("--study: '" + text + "' is not a study (cycletest, pick)");
}

const std::vector<Response>& responses(Study s) {
  static const std::vector<Response> cycle = {
      {"success_pct", "%", true, "seedlings fed into their cups of those present (S %)"}};
  // Lower is better where HU 2022 reads it so: its best condition has the smallest
  // inter-particle forces and deformations; mass lost and broken roots are damage.
  static const std::vector<Response> pick = {
      {"force_p90_n", "N", false, "inter-particle normal force at grip, 90th percentile (HU 2022 Figs. 16-18)"},
      {"overlap_p90_mm", "mm", false, "inter-particle overlap at grip, 90th percentile (HU 2022 Figs. 19-21)"},
      {"mass_lost_pct", "%", false, "plug mass not lifted with the main cluster"},
      {"bonds_broken_pct", "%", false, "root bonds broken"},
      {"pull_out_n", "N", false, "peak upward needle force while lifting"},
      {"grip_n", "N", true, "squeeze of one finger at grip"},
      {"success_pct", "%", true, "100 for a plug lifted whole and released over the cup, else 0"}};
  return s == Study::dem_pick ? pick : cycle;
}

const Response& response(Study s, const std::string& name) {
  std::string names;
  for (const auto& r : responses(s)) {
    if (r.name == name) return r;
    names += (names.empty() ? "" : ", ") + r.name;
  }
  throw ConfigError("--response: '" + name + "' is not a response of the " + to_string(s) + " study (" + names + ")");
}

double PickFigures::get(const std::string& name) const {
  if (name == "force_p90_n") return force_p90_n;
  if (name == "overlap_p90_mm") return overlap_p90_mm;
  if (name == "mass_lost_pct") return mass_lost_pct;
  if (name == "bonds_broken_pct") return bonds_broken_pct;
  if (name == "pull_out_n") return pull_out_n;
  if (name == "grip_n") return grip_n;
  throw std::out_of_range("no pick figure " + name);
}

double response_value(const RunRecord& r, const std::string& response) {
  if (response == "success_pct" || !r.pick) return r.result.success_pct;
  return r.pick->get(response);
}

double response_value(const Design& d, const RunRecord& r) { return response_value(r, d.request.response); }

const std::vector<Parameter>& parameters() {
  static const std::vector<Parameter> table = make_parameters();
  return table;
}

const Parameter& parameter(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& p : parameters()) {
    if (p.name == name) return p;
    names.push_back(p.name);
  }
  const auto near = nearest_names(name, names, 1);
  throw ConfigError("unknown parameter '" + name + "'" +
                    (near.empty() ? std::string() : " (did you mean '" + near.front() + "'?)") +
                    "; `rowfeed sweep --list` names them all");
}

namespace {

// A number as the whole text, or nullopt.
std::optional<double> parse_number(const std::string& t) {
  // Decimal only: strtod would also take hexadecimal (0x18); nan and inf are read, and the
  // range check names them.
  if (t.empty() || t.find_first_of(" \txX") != std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0') return std::nullopt;
  return v;
}

std::pair<std::string, std::string> split_assignment(const std::string& text, const char* option) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(std::string(option) + " '" + text + "': expected NAME=VALUES");
  return {text.substr(0, eq), text.substr(eq + 1)};
}

}  // namespace

Factor parse_factor(const std::string& text) {
  auto [name, rest] = split_assignment(text, "--factor");
  const Parameter& p = parameter(name);
  Factor f;
  f.name = name;
  if (rest.rfind("uniform:", 0) == 0) {
    const std::string body = rest.substr(8);
    const auto colon = body.find(':');
    const auto lo = parse_number(body.substr(0, colon));
    const auto hi = colon == std::string::npos ? std::nullopt : parse_number(body.substr(colon + 1));
    if (!lo || !hi) throw ConfigError("--factor " + text + ": expected " + name + "=uniform:LO:HI");
    for (double v : {*lo, *hi})
      if (auto why = p.check(v); !why.empty()) throw ConfigError("--factor " + why);
    if (!(*lo < *hi)) throw ConfigError("--factor " + text + ": LO must be below HI");
    if (!p.allowed.empty()) throw ConfigError("--factor " + name + ": takes only the values listed, not a uniform range");
    f.uniform = true;
    f.lo = *lo;
    f.hi = *hi;
    return f;
  }
  std::size_t start = 0;
  for (;;) {
    const auto comma = rest.find(',', start);
    const std::string item = rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto v = parse_number(item);
    if (!v) throw ConfigError("--factor " + name + ": level '" + item + "' is not a number");
    if (auto why = p.check(*v); !why.empty()) throw ConfigError("--factor " + why);
    if (std::find(f.levels.begin(), f.levels.end(), *v) != f.levels.end())
      throw ConfigError("--factor " + name + ": level " + num(*v) + " given twice");
    f.levels.push_back(*v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (f.levels.size() > 100) throw ConfigError("--factor " + name + ": at most 100 levels");
  return f;
}

std::pair<std::string, double> parse_setting(const std::string& text) {
  auto [name, rest] = split_assignment(text, "--set");
  const Parameter& p = parameter(name);
  const auto v = parse_number(rest);
  if (!v) throw ConfigError("--set " + name + ": '" + rest + "' is not a number");
  if (auto why = p.check(*v); !why.empty()) throw ConfigError("--set " + why);
  return {name, *v};
}

const char* to_string(Kind k) {
  switch (k) {
    case Kind::l9: return "L9";
    case Kind::factorial: return "factorial";
    case Kind::single: return "single";
    case Kind::montecarlo: return "montecarlo";
    case Kind::hu2022: return "hu2022";
  }
  return "?";
}

Kind parse_kind(const std::string& text) {
  for (Kind k : {Kind::l9, Kind::factorial, Kind::single, Kind::montecarlo, Kind::hu2022})
    if (text == to_string(k)) return k;
  throw ConfigError("--design: '" + text + "' is not a design (L9, factorial, single, montecarlo, hu2022)");
}

nlohmann::json Design::identity() const {
  const DesignRequest& r = request;
  nlohmann::json factors = nlohmann::json::array();
  for (const auto& f : r.factors) {
    if (f.uniform)
      factors.push_back({{"name", f.name}, {"uniform", {f.lo, f.hi}}});
    else
      factors.push_back({{"name", f.name}, {"levels", f.levels}});
  }
  nlohmann::json fixed = nlohmann::json::array();
  for (const auto& [name, v] : r.fixed) fixed.push_back({{"name", name}, {"value", v}});
  nlohmann::json j = {{"design", to_string(r.kind)}, {"factors", factors},  {"fixed", fixed},
          {"seeds", r.seeds},           {"base_seed", r.base_seed}, {"tray_cells", r.tray_cells},
          {"trays", r.trays},           {"rate_per_min", r.rate_per_min}, {"plug", r.plug},
          {"mc_runs", r.mc_runs},       {"config_digest", r.config_digest}, {"points", points()}};
  // A cycle-test study of S % has no study or response keys: its designs, digests and part
  // files are those of the versions before the pick study.
  if (r.study != Study::cycle_test || r.response != "success_pct") {
    j["study"] = to_string(r.study);
    j["response"] = r.response;
  }
  return j;
}

std::string Design::digest() const { return hex16(fnv1a(identity().dump())); }

Design make_design(const DesignRequest& req) {
  Design d;
  d.request = req;
  DesignRequest& r = d.request;
  if (r.seeds < 1 || r.seeds > 1000) throw ConfigError("--seeds: " + std::to_string(r.seeds) + " not in 1..1000");
  if (r.kind == Kind::hu2022) {
    // HU 2022 §4: depth 32/34/36 mm with the clamp starting 4 mm in, clamp start 2/4/6 mm at
    // depth 34 mm; one factor at a time around (34, 4), six seeds in its own reading.
    if (!r.factors.empty()) throw ConfigError("--design hu2022: has its own factors (pick.depth_mm, pick.clamp_start_mm)");
    if (r.study != Study::dem_pick) throw ConfigError("--design hu2022: a study of DEM picks (--study pick)");
    r.factors = {{"pick.depth_mm", {32, 34, 36}}, {"pick.clamp_start_mm", {2, 4, 6}}};
  }
  if (r.kind == Kind::l9 && r.factors.empty()) {
    // TIAN 2023 Table 2: tray (A), substrate moisture (B), seedling height (C), needle depth (D).
    r.factors = {{"tray.cells", {72, 105, 128}},
                 {"seedlings.moisture_mean_pct", {30, 40, 50}},
                 {"seedlings.height_mean_mm", {40, 50, 60}},
                 {"recipe.insertion_depth_mm", {36, 38, 40}}};
  }
  if (r.factors.empty()) throw ConfigError("--factor: the design names no factor (give --factor NAME=LEVELS)");
  if (r.factors.size() > 26) throw ConfigError("--factor: at most 26 factors (A-Z), got " + std::to_string(r.factors.size()));
  std::set<std::string> seen;
  for (const auto& f : r.factors) {
    (void)parameter(f.name);
    if (!seen.insert(f.name).second) throw ConfigError("--factor " + f.name + ": given twice");
    if (f.uniform != (r.kind == Kind::montecarlo))
      throw ConfigError("--factor " + f.name + (f.uniform ? ": uniform:LO:HI is for --design montecarlo"
                                                          : ": --design montecarlo draws from uniform:LO:HI ranges"));
    if (!f.uniform && f.levels.empty()) throw ConfigError("--factor " + f.name + ": no levels");
  }
  // --set NAME=V for a factor of a single-factor design is its value while the others are
  // swept (TIAN 2023 Fig. 11: moisture 40 %, height 50 mm, depth 38 mm); elsewhere it clashes.
  std::set<std::string> fixed_seen;
  for (const auto& [name, v] : r.fixed) {
    (void)parameter(name);
    if (!fixed_seen.insert(name).second) throw ConfigError("--set " + name + ": given twice");
    if (seen.count(name) && r.kind != Kind::single && r.kind != Kind::hu2022)
      throw ConfigError("--set " + name + ": also a factor (only --design single takes a factor's base value)");
  }
  // The plug.* parameters are the analytic plug's; another model would ignore them.
  auto analytic_only = [&r](const std::string& name, const char* option) {
    if (name.rfind("plug.", 0) == 0 && r.plug != "analytic")
      throw ConfigError(std::string(option) + " " + name + ": a parameter of the analytic plug model, not of --plug " + r.plug);
  };
  for (const auto& f : r.factors) analytic_only(f.name, "--factor");
  for (const auto& [name, v] : r.fixed) analytic_only(name, "--set");
  (void)response(r.study, r.response);
  if (r.study == Study::dem_pick && r.plug != "dem")
    throw ConfigError("--study pick: the pick is the DEM plug's (--plug dem), not --plug " + r.plug);
  // A parameter outside the study would be silently ignored; dem.* needs the DEM plug.
  auto in_study = [&r](const std::string& name, const char* option) {
    const Parameter& p = parameter(name);
    if (r.study == Study::dem_pick && !p.in_pick)
      throw ConfigError(std::string(option) + " " + name + ": not a parameter of a DEM pick (the pick study takes " +
                        "tray.cells, pick.* and dem.*)");
    if (r.study == Study::cycle_test && !p.in_cycle_test)
      throw ConfigError(std::string(option) + " " + name + ": a parameter of the pick study (--study pick)");
    if (r.study == Study::cycle_test && name.rfind("dem.", 0) == 0 && r.plug != "dem")
      throw ConfigError(std::string(option) + " " + name + ": a parameter of the DEM plug, not of --plug " + r.plug);
  };
  for (const auto& f : r.factors) in_study(f.name, "--factor");
  for (const auto& [name, v] : r.fixed) in_study(name, "--set");
  const std::size_t nf = r.factors.size();
  auto level_values = [&](const std::vector<int>& lv) {
    std::vector<std::optional<double>> v(nf);
    for (std::size_t f = 0; f < nf; ++f)
      if (lv[f] >= 0) v[f] = r.factors[f].levels[lv[f]];
    return v;
  };
  switch (r.kind) {
    case Kind::l9: {
      if (nf > 4) throw ConfigError("--design L9: at most 4 factors, got " + std::to_string(nf));
      for (const auto& f : r.factors)
        if (f.levels.size() != 3) throw ConfigError("--design L9: factor " + f.name + " needs 3 levels, got " +
                                                    std::to_string(f.levels.size()));
      for (const auto& row : doe::l9()) d.levels.emplace_back(row.begin(), row.begin() + static_cast<long>(nf));
      break;
    }
    case Kind::factorial: {
      std::vector<int> counts;
      double total = 1;
      for (const auto& f : r.factors) {
        counts.push_back(static_cast<int>(f.levels.size()));
        total *= static_cast<double>(f.levels.size());
      }
      if (total > 10000) throw ConfigError("--design factorial: " + num(total) + " points; at most 10000");
      d.levels = doe::full_factorial(counts);
      break;
    }
    case Kind::single:
    case Kind::hu2022:
      for (std::size_t f = 0; f < nf; ++f)
        for (std::size_t i = 0; i < r.factors[f].levels.size(); ++i) {
          std::vector<int> lv(nf, -1);
          lv[f] = static_cast<int>(i);
          d.levels.push_back(lv);
        }
      break;
    case Kind::montecarlo: {
      if (r.mc_runs < 1) throw ConfigError("--runs: --design montecarlo needs the number of points (--runs N)");
      if (r.mc_runs > 10000) throw ConfigError("--runs: at most 10000");
      // Point p's draws: one generator from the base seed and p, the factors in their order.
      for (int p = 0; p < r.mc_runs; ++p) {
        plant::Random rng(plant::Random::derive(r.base_seed ^ 0x4d4f4e5445434152ull, static_cast<std::uint64_t>(p)));
        std::vector<std::optional<double>> v;
        for (const auto& f : r.factors) v.emplace_back(f.lo + (f.hi - f.lo) * rng.uniform());
        d.levels.emplace_back(nf, -1);
        d.values.push_back(v);
      }
      break;
    }
  }
  if (r.kind != Kind::montecarlo)
    for (const auto& lv : d.levels) d.values.push_back(level_values(lv));
  if (static_cast<double>(d.points()) * r.seeds > 100000)
    throw ConfigError("--seeds: " + std::to_string(d.points()) + " points x " + std::to_string(r.seeds) +
                      " seeds is over 100000 runs");
  return d;
}

Design design_from_identity(const nlohmann::json& j) {
  try {
    DesignRequest r;
    r.kind = parse_kind(j.at("design").get<std::string>());
    r.study = parse_study(j.value("study", std::string("cycletest")));
    r.response = j.value("response", std::string("success_pct"));
    const bool preset = r.kind == Kind::hu2022;  // make_design puts its factors back
    for (const auto& f : j.at("factors")) {
      if (preset) break;
      Factor x;
      x.name = f.at("name").get<std::string>();
      if (f.contains("uniform")) {
        x.uniform = true;
        x.lo = f.at("uniform").at(0).get<double>();
        x.hi = f.at("uniform").at(1).get<double>();
      } else {
        x.levels = f.at("levels").get<std::vector<double>>();
      }
      r.factors.push_back(x);
    }
    for (const auto& s : j.at("fixed")) r.fixed.emplace_back(s.at("name").get<std::string>(), s.at("value").get<double>());
    r.seeds = j.at("seeds").get<int>();
    r.base_seed = j.at("base_seed").get<std::uint64_t>();
    r.tray_cells = j.at("tray_cells").get<int>();
    r.trays = j.at("trays").get<int>();
    r.rate_per_min = j.at("rate_per_min").get<double>();
    r.plug = j.at("plug").get<std::string>();
    r.mc_runs = j.at("mc_runs").get<int>();
    r.config_digest = j.at("config_digest").get<std::string>();
    Design d = make_design(r);
    if (d.identity() != j) throw ConfigError("the design does not rebuild to the same points");
    return d;
  } catch (const nlohmann::json::exception& e) {
    throw ConfigError(std::string("design: ") + e.what());
  }
}

std::string config_digest(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> names;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file()) names.push_back(fs::relative(it->path(), dir).generic_string());
  std::sort(names.begin(), names.end());
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const auto& n : names) {
    std::ifstream in(fs::path(dir) / n, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    h = fnv1a(n + '\0' + s.str() + '\0', h);
  }
  return hex16(h);
}

RunSetup setup_for(const rig::ConfigFolder& config, const Design& d, int point) {
  const DesignRequest& r = d.request;
  RunSetup s{config, {}, r.rate_per_min, {}, {}, nlohmann::json::object()};
  s.test.tray_cells = r.tray_cells;
  s.test.trays = r.trays;
  s.test.plug = r.plug;
  std::string shown;  // the point's settings, for messages
  for (const auto& p : parameters()) {
    std::optional<double> v;
    for (const auto& [name, x] : r.fixed)
      if (name == p.name) v = x;
    for (std::size_t f = 0; f < r.factors.size(); ++f)
      if (r.factors[f].name == p.name && d.values[static_cast<std::size_t>(point)][f])
        v = d.values[static_cast<std::size_t>(point)][f];
    if (!v) continue;
    p.apply(s, *v);
    shown += (shown.empty() ? "" : ", ") + p.name + "=" + num(*v);
  }
  const std::string where = "point " + std::to_string(point + 1) + " (" + shown + ")";
  // The DEM's parameters as its reader takes them (a bond strength of 0 is a plug that cannot
  // hold; the reader still decides the ranges).
  try {
    (void)plant::dem::dem_params_from_json(s.dem_params, "dem.* parameters");
  } catch (const ConfigError& e) {
    throw ConfigError(where + ": " + e.what());
  }
  if (r.study == Study::dem_pick) {
    if (s.pick.clamp_start_mm > s.pick.depth_mm)
      throw ConfigError(where + ": pick.clamp_start_mm " + num(s.pick.clamp_start_mm) +
                        " mm is deeper than pick.depth_mm " + num(s.pick.depth_mm) + " mm (the needles close on the way in)");
    try {
      (void)plant::dem::hu2022_path(s.pick.depth_mm, s.pick.clamp_start_mm, s.pick.speed_mm_s);
    } catch (const ConfigError& e) {
      throw ConfigError(where + ": " + e.what());
    }
    return s;
  }
  s.config.plug_source.params = s.dem_params;
  auto edits = s.recipe_edits;
  s.test.adjust_recipe = [edits](sequences::Recipe& rec) {
    for (const auto& e : edits) e(rec);
  };
  // The recipe the point runs, checked as a recipe file is.
  sequences::Recipe rec = rig::load_recipe(s.config, "", s.test.tray_cells);
  s.test.adjust_recipe(rec);
  if (rec.clamp_start_mm < -20 || rec.clamp_start_mm > 30)
    throw ConfigError(where + ": the clamp start would be " + num(rec.clamp_start_mm) + " mm, not in [-20, 30] mm");
  if (rec.insertion_depth_mm <= rec.clamp_start_mm)
    throw ConfigError(where + ": the insertion depth must be deeper than the clamp start");
  if (rec.rod_stroke_mm() > 50.0)
    throw ConfigError(where + ": the push rod would need " + num(rec.rod_stroke_mm()) + " mm of stroke; it has 50 mm");
  return s;
}

void check_design(const rig::ConfigFolder& config, const Design& d) {
  for (int p = 0; p < d.points(); ++p) (void)setup_for(config, d, p);
}

nlohmann::json to_json(const RunRecord& r) {
  const SeedRun& x = r.result;
  nlohmann::json j = {{"run", r.run},         {"point", r.point},         {"replicate", r.replicate},
                      {"seed", x.seed},       {"cells", r.cells},         {"seedlings", x.seedlings},
                      {"s1", x.pick_failures}, {"s2", x.broken},          {"s3", x.drop_failures},
                      {"success_pct", x.success_pct}, {"late_cycles", x.late_cycles},
                      {"achieved_rate_per_min", r.achieved_rate_per_min}};
  j["alarm"] = x.alarm ? nlohmann::json(*x.alarm) : nlohmann::json(nullptr);
  if (r.pick) {
    const PickFigures& p = *r.pick;
    j["pick"] = {{"lifted", p.lifted},           {"broken", p.broken},           {"released", p.released},
                 {"mass_lost_pct", p.mass_lost_pct}, {"pull_out_n", p.pull_out_n}, {"grip_n", p.grip_n},
                 {"bonds_broken_pct", p.bonds_broken_pct}, {"force_p90_n", p.force_p90_n},
                 {"overlap_p90_mm", p.overlap_p90_mm}};
  }
  return j;
}

RunRecord run_from_json(const nlohmann::json& j) {
  RunRecord r;
  SeedRun& x = r.result;
  r.run = j.at("run").get<int>();
  r.point = j.at("point").get<int>();
  r.replicate = j.at("replicate").get<int>();
  x.seed = j.at("seed").get<std::uint64_t>();
  r.cells = j.at("cells").get<int>();
  x.seedlings = j.at("seedlings").get<int>();
  x.pick_failures = j.at("s1").get<int>();
  x.broken = j.at("s2").get<int>();
  x.drop_failures = j.at("s3").get<int>();
  x.success_pct = j.at("success_pct").get<double>();
  x.late_cycles = j.at("late_cycles").get<int>();
  r.achieved_rate_per_min = j.at("achieved_rate_per_min").get<double>();
  if (!j.at("alarm").is_null()) x.alarm = j.at("alarm").get<std::string>();
  if (j.contains("pick")) {
    const auto& q = j.at("pick");
    PickFigures p;
    p.lifted = q.at("lifted").get<bool>();
    p.broken = q.at("broken").get<bool>();
    p.released = q.at("released").get<bool>();
    p.mass_lost_pct = q.at("mass_lost_pct").get<double>();
    p.pull_out_n = q.at("pull_out_n").get<double>();
    p.grip_n = q.at("grip_n").get<double>();
    p.bonds_broken_pct = q.at("bonds_broken_pct").get<double>();
    p.force_p90_n = q.at("force_p90_n").get<double>();
    p.overlap_p90_mm = q.at("overlap_p90_mm").get<double>();
    r.pick = p;
  }
  return r;
}

namespace {

// One DEM pick as `rowfeed dem --depth D --clamp-start C --seed S` runs it: the packing of
// seed S (from the cache) with its bonds drawn from S, on HU 2022's path with the drop.
void run_pick(const RunSetup& s, std::uint64_t seed, plant::dem::PackingCache& cache, RunRecord& out) {
  namespace dem = plant::dem;
  dem::PlugSetup setup;
  setup.params = dem::dem_params_from_json(s.dem_params, "dem.* parameters");
  setup.packing = cache.get(setup.params, dem::CellGeometry::for_tray(s.test.tray_cells), seed);
  setup.seedling.moisture_pct = s.pick.moisture_pct;
  setup.seedling.root_binding = s.pick.root_binding;
  setup.seedling.height_mm = s.pick.height_mm;
  setup.seedling.seed = seed;
  const dem::PickResult p = dem::run_pick(
      setup, dem::hu2022_conditions(s.test.tray_cells, s.pick.depth_mm, s.pick.clamp_start_mm, s.pick.speed_mm_s));
  PickFigures f;
  f.lifted = p.lifted;
  f.broken = p.broken;
  f.released = p.released;
  f.mass_lost_pct = 100.0 * p.mass_lost_fraction;
  f.pull_out_n = p.pull_out_force_n;
  f.grip_n = p.grip_force_n;
  f.bonds_broken_pct = p.root_bonds_total ? 100.0 * p.root_bonds_broken / p.root_bonds_total : 0.0;
  f.force_p90_n = p.force_p90_n;
  f.overlap_p90_mm = p.overlap_p90_mm;
  out.pick = f;
  // One seedling: S1 not lifted, S2 torn, S3 whole but not off the needles over the cup.
  SeedRun& x = out.result;
  x.seed = seed;
  x.seedlings = 1;
  x.pick_failures = p.lifted ? 0 : 1;
  x.broken = p.lifted && p.broken ? 1 : 0;
  x.drop_failures = p.lifted && !p.broken && !p.released ? 1 : 0;
  x.success_pct = x.pick_failures + x.broken + x.drop_failures == 0 ? 100.0 : 0.0;
  out.cells = 1;
}

RunRecord run_one(const rig::ConfigFolder& config, const Design& d, int run, plant::dem::PackingCache& cache) {
  RunRecord out;
  out.run = run;
  out.point = run / d.request.seeds;
  out.replicate = run % d.request.seeds;
  RunSetup s = setup_for(config, d, out.point);
  s.test.seed = d.seed_of(run);
  if (d.request.study == Study::dem_pick) {
    run_pick(s, s.test.seed, cache, out);
    return out;
  }
  const rig::RateResult r = rig::run_cycle_test(s.config, s.test, s.rate_per_min);
  out.result = seed_run(s.test.seed, r);
  out.cells = r.cells;
  out.achieved_rate_per_min = r.achieved_rate_per_min;
  return out;
}

}  // namespace

std::vector<RunRecord> run_range(const rig::ConfigFolder& config, const Design& d, int first, int last, int jobs,
                                 const Progress& progress) {
  const int total = std::max(0, last - first);
  std::vector<RunRecord> out(static_cast<std::size_t>(total));
  std::atomic<int> next{0};
  std::mutex m;
  int done = 0;
  std::exception_ptr error;
  if (progress) progress(0, total);
  // The pick study's packings: filled once per seed and kept (on disk too) for every point.
  plant::dem::PackingCache cache(plant::dem::default_packing_cache_dir());
  auto work = [&] {
    for (int k; (k = next++) < total;) {
      try {
        out[static_cast<std::size_t>(k)] = run_one(config, d, first + k, cache);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m);
        if (!error) error = std::current_exception();
        next = total;  // stop the others at their next run
        return;
      }
      std::lock_guard<std::mutex> lock(m);
      ++done;
      if (progress) progress(done, total);
    }
  };
  const int threads = std::clamp(jobs, 1, std::max(1, total));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return out;
}

std::pair<int, int> shard_runs(const Design& d, int shard, int shards) {
  const long long n = d.runs();
  return {static_cast<int>((shard - 1) * n / shards), static_cast<int>(shard * n / shards)};
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto whole = [](const std::string& t) -> std::optional<int> {
    if (t.empty() || t.size() > 5 || t.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
    return std::stoi(t);
  };
  const auto i = slash == std::string::npos ? std::nullopt : whole(text.substr(0, slash));
  const auto n = slash == std::string::npos ? std::nullopt : whole(text.substr(slash + 1));
  if (!i || !n) throw ConfigError("--shard: '" + text + "' is not I/N (e.g. 2/4)");
  if (*n < 1 || *n > 10000) throw ConfigError("--shard " + text + ": N not in 1..10000");
  if (*i < 1 || *i > *n) throw ConfigError("--shard " + text + ": I not in 1.." + std::to_string(*n));
  return {*i, *n};
}

namespace {
constexpr const char* kTrailer = "#rowfeed-sweep-part ";
}

std::string part_name(const Design& d, int shard, int shards) {
  return "sweep-" + d.digest() + "-part-" + std::to_string(shard) + "-of-" + std::to_string(shards) + ".json";
}

std::string part_text(const Design& d, int shard, int shards, const std::vector<RunRecord>& runs) {
  nlohmann::json j = {{"format", "rowfeed-sweep-part/1"}, {"design", d.identity()}, {"digest", d.digest()},
                      {"shard", shard},                   {"shards", shards},       {"runs", nlohmann::json::array()}};
  for (const auto& r : runs) j["runs"].push_back(to_json(r));
  const std::string body = j.dump(1) + "\n";
  return body + kTrailer + d.digest() + " " + std::to_string(shard) + "/" + std::to_string(shards) + " " +
         std::to_string(runs.size()) + " " + hex16(fnv1a(body)) + "\n";
}

std::optional<Part> read_part(const std::string& path, std::string* why) {
  auto no = [why](const std::string& w) -> std::optional<Part> {
    if (why) *why = w;
    return std::nullopt;
  };
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return no("it is a folder");
  std::ifstream in(path, std::ios::binary);
  if (!in) return no("cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  if (text.empty() || text.back() != '\n') return no("truncated (no complete last line)");
  const auto cut = text.rfind('\n', text.size() - 2);
  const std::string body = cut == std::string::npos ? "" : text.substr(0, cut + 1);
  const std::string trailer = text.substr(body.size(), text.size() - body.size() - 1);
  if (trailer.rfind(kTrailer, 0) != 0) return no("truncated (no trailer line)");
  std::istringstream t(trailer.substr(std::string(kTrailer).size()));
  std::string digest, shard_text, checksum;
  std::size_t count = 0;
  if (!(t >> digest >> shard_text >> count >> checksum)) return no("its trailer line is damaged");
  if (checksum != hex16(fnv1a(body))) return no("its checksum does not match its contents");
  try {
    const auto j = nlohmann::json::parse(body);
    Part p;
    p.design = design_from_identity(j.at("design"));
    p.shard = j.at("shard").get<int>();
    p.shards = j.at("shards").get<int>();
    if (p.design.digest() != digest || j.at("digest").get<std::string>() != digest)
      return no("its design digest does not match its design");
    if (shard_text != std::to_string(p.shard) + "/" + std::to_string(p.shards) || p.shard < 1 || p.shard > p.shards)
      return no("its shard is not the trailer's");
    for (const auto& r : j.at("runs")) p.runs.push_back(run_from_json(r));
    const auto [first, last] = shard_runs(p.design, p.shard, p.shards);
    if (p.runs.size() != count || static_cast<int>(count) != last - first) return no("it holds the wrong number of runs");
    for (std::size_t k = 0; k < p.runs.size(); ++k)
      if (p.runs[k].run != first + static_cast<int>(k)) return no("its runs are not the shard's");
    return p;
  } catch (const std::exception& e) {
    return no(std::string("not a part file (") + e.what() + ")");
  }
}

std::vector<RunRecord> merge_parts(const std::vector<Part>& parts, const std::vector<std::string>& names,
                                   Design* design) {
  if (parts.empty()) throw ConfigError("merge: no part files");
  const Part& first = parts.front();
  std::map<int, std::string> by_shard;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Part& p = parts[k];
    if (p.design.digest() != first.design.digest())
      throw ConfigError("merge: " + names[k] + " is of design " + p.design.digest() + ", " + names[0] + " of " +
                        first.design.digest() + "; parts of different designs");
    if (p.shards != first.shards)
      throw ConfigError("merge: " + names[k] + " is shard " + std::to_string(p.shard) + " of " +
                        std::to_string(p.shards) + ", " + names[0] + " one of " + std::to_string(first.shards));
    if (auto [it, fresh] = by_shard.emplace(p.shard, names[k]); !fresh)
      throw ConfigError("merge: shard " + std::to_string(p.shard) + "/" + std::to_string(p.shards) +
                        " given twice (" + it->second + ", " + names[k] + ")");
  }
  std::string missing;
  for (int s = 1; s <= first.shards; ++s)
    if (!by_shard.count(s)) missing += (missing.empty() ? "" : ", ") + std::to_string(s);
  if (!missing.empty())
    throw ConfigError("merge: shard" + std::string(missing.find(',') != std::string::npos ? "s " : " ") + missing +
                      " of " + std::to_string(first.shards) + " missing");
  std::vector<const Part*> ordered(static_cast<std::size_t>(first.shards));
  for (const auto& p : parts) ordered[static_cast<std::size_t>(p.shard - 1)] = &p;
  std::vector<RunRecord> runs;
  for (const Part* p : ordered) runs.insert(runs.end(), p->runs.begin(), p->runs.end());
  *design = first.design;
  return runs;
}

}  // namespace rowfeed::tools::sweep
