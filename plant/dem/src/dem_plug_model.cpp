#include "plant/dem/dem_plug_model.hpp"

#include <algorithm>
#include <filesystem>
#include <atomic>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/config_error.hpp"
#include "common/parallel_for.hpp"

namespace rowfeed::plant::dem {

DemPlugModel::DemPlugModel(DemModelOptions options)
    : options_(std::move(options)), cache_(std::make_shared<PackingCache>(options_.cache_dir)) {
  if (options_.packing_variants < 1)
    throw rowfeed::ConfigError("dem: packing_variants: expected >= 1");
}

PlugSetup DemPlugModel::setup_for(const plant::PickConditions& c, const plant::Seedling& s) {
  PlugSetup setup;
  setup.params = options_.params;
  const CellGeometry cell{c.cell_top_mm, c.cell_bottom_mm, c.cell_depth_mm};
  const auto variant = s.seed % static_cast<std::uint64_t>(options_.packing_variants);
  setup.packing = cache_->get(options_.params, cell, 1000u * static_cast<unsigned>(c.tray_cells) + variant);
  setup.seedling = s;
  return setup;
}

PickResult DemPlugModel::pick_detailed(const plant::PickConditions& c, const plant::Seedling& s) {
  return run_pick(setup_for(c, s), c);
}

plant::PickOutcome DemPlugModel::to_outcome(const PickResult& r) {
  plant::PickOutcome o;
  o.lifted = r.lifted;
  o.broken = r.broken;
  o.mass_lost_fraction = r.mass_lost_fraction;
  o.pull_out_force_n = r.pull_out_force_n;
  o.grip_force_n = r.grip_force_n;
  o.root_damage = r.root_bonds_total > 0
                      ? static_cast<double>(r.root_bonds_broken) / r.root_bonds_total
                      : 0.0;
  o.release_speed_mm_s = r.release_speed_mm_s;
  o.release_delay_s = r.release_delay_s;
  o.stuck_on_needles = r.drop_simulated && !r.released;
  return o;
}

plant::PickOutcome DemPlugModel::pick(const plant::PickConditions& c, const plant::Seedling& s) {
  if (!s.present) return plant::PickOutcome{};
  return to_outcome(pick_detailed(c, s));
}

std::vector<plant::PickOutcome> DemPlugModel::pick_row(
    std::span<const plant::PickConditions> conditions, std::span<const plant::Seedling> seedlings) {
  if (conditions.size() != seedlings.size())
    throw rowfeed::ConfigError("dem: pick_row: conditions and seedlings differ in length");
  // Packings first (each is a pure function of its key), then the picks in parallel.
  std::vector<PlugSetup> setups(conditions.size());
  for (std::size_t k = 0; k < conditions.size(); ++k)
    if (seedlings[k].present) setups[k] = setup_for(conditions[k], seedlings[k]);
  std::vector<plant::PickOutcome> out(conditions.size());
  parallel_for(conditions.size(), options_.threads, [&](std::size_t k) {
    if (seedlings[k].present) out[k] = to_outcome(run_pick(setups[k], conditions[k]));
  });
  return out;
}

// ---- surrogate -------------------------------------------------------------------

nlohmann::json SurrogateTable::to_json() const {
  nlohmann::json j;
  j["axes"] = {{"depth_mm", axes[0]}, {"clamp_start_mm", axes[1]}, {"speed_mm_s", axes[2]},
               {"moisture_pct", axes[3]}, {"root_binding", axes[4]}};
  j["outputs"] = {"p_lifted", "p_broken", "mass_lost_fraction", "pull_out_force_n", "root_damage"};
  j["values"] = nlohmann::json::array();
  for (const auto& v : values) j["values"].push_back(v);
  return j;
}

SurrogateTable SurrogateTable::from_json(const nlohmann::json& j) {
  SurrogateTable t;
  static const char* names[kSurrogateAxes] = {"depth_mm", "clamp_start_mm", "speed_mm_s",
                                              "moisture_pct", "root_binding"};
  if (!j.is_object() || !j.contains("axes") || !j["axes"].is_object())
    throw rowfeed::ConfigError("surrogate: axes: expected an object of 5 number arrays");
  std::size_t count = 1;
  for (int a = 0; a < kSurrogateAxes; ++a) {
    const auto& ax = j["axes"];
    if (!ax.contains(names[a]) || !ax[names[a]].is_array() || ax[names[a]].empty())
      throw rowfeed::ConfigError(std::string("surrogate: axes.") + names[a] +
                                      ": expected a non-empty array of increasing numbers");
    for (const auto& v : ax[names[a]]) {
      if (!v.is_number())
        throw rowfeed::ConfigError(std::string("surrogate: axes.") + names[a] + ": expected numbers");
      if (!t.axes[a].empty() && v.get<double>() <= t.axes[a].back())
        throw rowfeed::ConfigError(std::string("surrogate: axes.") + names[a] + ": expected increasing values");
      t.axes[a].push_back(v.get<double>());
    }
    count *= t.axes[a].size();
  }
  if (!j.contains("values") || !j["values"].is_array() || j["values"].size() != count)
    throw rowfeed::ConfigError("surrogate: values: expected " + std::to_string(count) +
                                    " rows of 5 numbers");
  for (const auto& row : j["values"]) {
    if (!row.is_array() || row.size() != 5)
      throw rowfeed::ConfigError("surrogate: values: expected rows of 5 numbers");
    std::array<double, 5> v{};
    for (int k = 0; k < 5; ++k) {
      if (!row[static_cast<std::size_t>(k)].is_number())
        throw rowfeed::ConfigError("surrogate: values: expected numbers");
      v[static_cast<std::size_t>(k)] = row[static_cast<std::size_t>(k)].get<double>();
    }
    t.values.push_back(v);
  }
  return t;
}

std::array<double, 5> SurrogateTable::eval(const std::array<double, kSurrogateAxes>& at) const {
  std::size_t lo[kSurrogateAxes];
  double w[kSurrogateAxes];
  std::size_t stride[kSurrogateAxes];
  std::size_t s = 1;
  for (int a = kSurrogateAxes - 1; a >= 0; --a) {
    stride[a] = s;
    s *= axes[a].size();
  }
  for (int a = 0; a < kSurrogateAxes; ++a) {
    const auto& ax = axes[a];
    if (ax.size() == 1) {
      lo[a] = 0;
      w[a] = 0.0;
      continue;
    }
    const double v = std::clamp(at[a], ax.front(), ax.back());
    std::size_t k = 0;
    while (k + 2 < ax.size() && v > ax[k + 1]) ++k;
    lo[a] = k;
    w[a] = (v - ax[k]) / (ax[k + 1] - ax[k]);
  }
  std::array<double, 5> out{};
  for (int corner = 0; corner < (1 << kSurrogateAxes); ++corner) {
    double weight = 1.0;
    std::size_t idx = 0;
    for (int a = 0; a < kSurrogateAxes; ++a) {
      const bool up = (corner >> a) & 1;
      if (up && axes[a].size() == 1) {
        weight = 0.0;
        break;
      }
      weight *= up ? w[a] : 1.0 - w[a];
      idx += (lo[a] + (up ? 1 : 0)) * stride[a];
    }
    if (weight == 0.0) continue;
    for (int k = 0; k < 5; ++k) out[static_cast<std::size_t>(k)] += weight * values[idx][static_cast<std::size_t>(k)];
  }
  return out;
}

SurrogatePlugModel SurrogatePlugModel::load(const std::string& path) {
  return SurrogatePlugModel(SurrogateTable::from_json(rowfeed::load_json_file(path)));
}

std::array<double, 5> SurrogateTable::read(const plant::PickConditions& c, const plant::Seedling& s) const {
  auto v = eval({c.insertion_depth_mm, c.clamp_start_depth_mm, c.insertion_speed_mm_s, s.moisture_pct,
                 s.root_binding});
  for (const int k : {0, 1, 2, 4}) v[static_cast<std::size_t>(k)] = std::clamp(v[static_cast<std::size_t>(k)], 0.0, 1.0);
  v[3] = std::max(v[3], 0.0);
  return v;
}

plant::PickOutcome SurrogatePlugModel::pick(const plant::PickConditions& c, const plant::Seedling& s) {
  plant::PickOutcome o;
  if (!s.present) return o;
  const auto v = table_.read(c, s);
  SplitMix64 rng{s.seed ^ 0x5A11E6A7Eull};
  const double u1 = rng.uniform(), u2 = rng.uniform();
  o.lifted = u1 < v[0];
  o.broken = o.lifted && u2 < std::clamp(v[1] / std::max(v[0], 1e-9), 0.0, 1.0);
  o.mass_lost_fraction = v[2];
  o.pull_out_force_n = v[3];
  o.root_damage = v[4];
  return o;
}

nlohmann::json SurrogateFit::to_json() const {
  nlohmann::json j = table.to_json();
  j["dem_runs"] = dem_runs;
  j["fit_error"] = {{"check_points", check_points},
                    {"rms_mass_lost_fraction", rms_mass_lost},
                    {"rms_pull_out_force_n", rms_pull_out_n},
                    {"lifted_agreement", lifted_agreement}};
  return j;
}

SurrogateFitSpec hu2022_fit_spec() {
  SurrogateFitSpec spec;
  // Clamp start reaches down to the machine's recipes (72-cell: -11 mm, the rod starts above
  // the plug) and up to HU et al. 2022's 2-6 mm.
  spec.axes = {std::vector<double>{30, 34, 38}, {-12, -4, 4}, {200, 280}, {30, 45, 60}, {0.5, 1.0, 1.5}};
  spec.conditions = [](double depth_mm, double clamp_mm, double speed_mm_s) {
    return hu2022_conditions(72, depth_mm, clamp_mm, speed_mm_s);
  };
  spec.paths = "HU et al. 2022";
  return spec;
}

SurrogateFit fit_surrogate(const DemModelOptions& options, int variants, int checks,
                           const SurrogateFitSpec& spec, const FitProgress& progress) {
  SurrogateFit fit;
  auto& t = fit.table;
  t.axes = spec.axes;
  for (const auto& a : t.axes)
    if (a.empty()) throw rowfeed::ConfigError("surrogate fit: an axis has no nodes");
  DemPlugModel model(options);
  struct Job {
    std::array<double, 5> at;
    int variant;
  };
  std::vector<Job> jobs;
  std::size_t nodes = 1;
  for (const auto& a : t.axes) nodes *= a.size();
  for (std::size_t n = 0; n < nodes; ++n) {
    std::array<double, 5> at{};
    std::size_t rest = n;
    for (int a = kSurrogateAxes - 1; a >= 0; --a) {
      at[static_cast<std::size_t>(a)] = t.axes[a][rest % t.axes[a].size()];
      rest /= t.axes[a].size();
    }
    for (int v = 0; v < variants; ++v) jobs.push_back({at, v});
  }
  SplitMix64 rng{0xF17ull};
  for (int c = 0; c < checks; ++c) {
    std::array<double, 5> at{};
    for (int a = 0; a < kSurrogateAxes; ++a)
      at[static_cast<std::size_t>(a)] = t.axes[a].front() + (t.axes[a].back() - t.axes[a].front()) * rng.uniform();
    jobs.push_back({at, 0});
  }
  // The paths first, in job order on this thread (a spec may run the machine to get them).
  std::map<std::array<double, 3>, plant::PickConditions> paths;
  for (const auto& j : jobs) {
    const std::array<double, 3> key{j.at[0], j.at[1], j.at[2]};
    if (!paths.count(key)) paths.emplace(key, spec.conditions(key[0], key[1], key[2]));
  }
  std::vector<PickResult> res(jobs.size());
  std::mutex progress_mu;
  std::size_t done = 0;
  parallel_for(jobs.size(), options.threads, [&](std::size_t k) {
    const auto& j = jobs[k];
    const plant::PickConditions& c = paths.at({j.at[0], j.at[1], j.at[2]});
    plant::Seedling s;
    s.moisture_pct = j.at[3];
    s.root_binding = j.at[4];
    s.seed = static_cast<std::uint64_t>(j.variant) * 7919u + 1u;
    res[k] = model.pick_detailed(c, s);
    if (!progress) return;
    std::lock_guard<std::mutex> lock(progress_mu);
    progress(++done, jobs.size());
  });
  fit.dem_runs = static_cast<int>(jobs.size());
  t.values.assign(nodes, {});
  for (std::size_t n = 0; n < nodes; ++n) {
    std::array<double, 5> acc{};
    for (int v = 0; v < variants; ++v) {
      const PickResult& r = res[n * static_cast<std::size_t>(variants) + static_cast<std::size_t>(v)];
      acc[0] += r.lifted ? 1.0 : 0.0;
      acc[1] += r.broken ? 1.0 : 0.0;
      acc[2] += r.mass_lost_fraction;
      acc[3] += r.pull_out_force_n;
      acc[4] += r.root_bonds_total > 0 ? static_cast<double>(r.root_bonds_broken) / r.root_bonds_total : 0.0;
    }
    for (double& a : acc) a /= variants;
    t.values[n] = acc;
  }
  double se_m = 0.0, se_f = 0.0;
  int agree = 0;
  for (int c = 0; c < checks; ++c) {
    const std::size_t k = nodes * static_cast<std::size_t>(variants) + static_cast<std::size_t>(c);
    const auto v = t.eval(jobs[k].at);
    se_m += std::pow(v[2] - res[k].mass_lost_fraction, 2);
    se_f += std::pow(v[3] - res[k].pull_out_force_n, 2);
    agree += ((v[0] >= 0.5) == res[k].lifted) ? 1 : 0;
  }
  fit.check_points = checks;
  if (checks > 0) {
    fit.rms_mass_lost = std::sqrt(se_m / checks);
    fit.rms_pull_out_n = std::sqrt(se_f / checks);
    fit.lifted_agreement = static_cast<double>(agree) / checks;
  }
  return fit;
}

void register_plug_models(plant::PlugModelRegistry& registry) {
  registry.add("dem", "particles, slow", true, [](const plant::PlugModelSource& s) {
    DemModelOptions o;
    o.cache_dir = default_packing_cache_dir();  // settled once, reused by later runs
    nlohmann::json j = s.params_file.empty() ? nlohmann::json::object() : load_json_file(s.params_file);
    j.merge_patch(s.params);
    if (!j.empty())
      o.params = dem_params_from_json(j, s.params_file.empty() ? std::string("dem parameters") : s.params_file);
    return std::make_unique<DemPlugModel>(o);
  });
  registry.add("surrogate", "table fitted from dem", false, [](const plant::PlugModelSource& s) {
    return std::make_unique<SurrogatePlugModel>(
        SurrogatePlugModel::load((std::filesystem::path(s.data_dir) / "surrogate_72.json").string()));
  });
}

}  // namespace rowfeed::plant::dem
