#include "plant/world.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "plant/analytic_plug.hpp"
#include "plant/plug_registry.hpp"
#include "common/json_reader.hpp"

namespace rowfeed::plant {

SeedlingModels SeedlingModels::from_json(const nlohmann::json& models, const std::string& origin) {
  SeedlingModels m;
  JsonReader r(models, origin);
  if (auto s = r.sub("seedlings")) m.population = SeedlingPopulation::from_json(s->json(), s->where());
  if (auto d = r.sub("drop")) m.drop = DropParams::from_json(d->json(), d->where());
  r.check_keys({"analytic_plug"});  // read by the analytic plug model
  return m;
}

World::World(MachineParams machine, SeedlingModels models, std::unique_ptr<PlugModel> plug,
             const WorldOptions& options)
    : options_(options),
      plug_(std::move(plug)),
      machine_(std::move(machine), options.tray_cells, options.trays, options.seed),
      handling_(*plug_, models.population, options.seed, models.drop) {
  for (const auto& f : options_.faults) machine_.inject(f);
}

void PlugModelRegistry::add(std::string name, std::string summary, bool takes_params, Factory make) {
  entries_.push_back({std::move(name), std::move(summary), takes_params, std::move(make)});
}

std::unique_ptr<PlugModel> PlugModelRegistry::make(std::string_view name, const PlugModelSource& source) const {
  auto it = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.name == name; });
  if (it == entries_.end()) {
    std::string known;
    for (const auto& e : entries_) known += (known.empty() ? "" : ", ") + e.name;
    throw ConfigError("unknown plug model '" + std::string(name) + "' (" + known + ")");
  }
  if (!source.params_file.empty() && !it->takes_params)
    throw ConfigError("plug model " + it->name + " takes no parameter file (" + source.params_file + ")");
  if (!source.params.empty() && !it->takes_params)
    throw ConfigError("plug model " + it->name + " takes no parameters (" + source.params.dump() + ")");
  return it->make(source);
}

std::vector<std::string> PlugModelRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& e : entries_) out.push_back(e.name);
  return out;
}

std::string PlugModelRegistry::summary() const {
  std::string out;
  for (const auto& e : entries_) out += (out.empty() ? "" : ", ") + e.name + " (" + e.summary + ")";
  return out;
}

void register_analytic_plug_model(PlugModelRegistry& registry) {
  registry.add("analytic", "TIAN et al. 2023 eqs. 9-13, fast", false, [](const PlugModelSource& s) {
    AnalyticPlugParams p;
    JsonReader r(s.models, s.models_origin);
    if (auto a = r.sub("analytic_plug")) p = AnalyticPlugParams::from_json(a->json(), a->where());
    return std::make_unique<AnalyticPlugModel>(p);
  });
}

}  // namespace rowfeed::plant
