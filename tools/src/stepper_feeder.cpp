#include "stepper_feeder.hpp"

#include "cycle_run.hpp"

namespace rowfeed::tools {

FeederSim::FeederSim(const CommonOptions& common, const FeederSimOptions& opt)
    : rig(common, SimRig::Options{opt.tray_cells, opt.trays, opt.seed, opt.faults}),
      recipe(opt.recipe_file.empty() ? sequences::Recipe::for_tray(common.config_dir, opt.tray_cells)
                                     : sequences::Recipe::load(opt.recipe_file)),
      backdoor(*rig.backend),
      trays(opt.trays) {
  if (opt.rate_per_min > 0) recipe.rate_per_min = opt.rate_per_min;
  const std::string path = config_file(common, "plant_models.json");
  nlohmann::json models = std::filesystem::exists(path) ? rowfeed::load_json_file(path) : nlohmann::json::object();
  if (models.contains("seedlings"))
    population = plant::SeedlingPopulation::from_json(models["seedlings"], path + ": seedlings");
  plant::DropParams drop;
  if (models.contains("drop")) drop = plant::DropParams::from_json(models["drop"], path + ": drop");
  plug = make_plug_model(common, opt.plug);
  handling = std::make_unique<plant::SeedlingHandling>(*plug, population, opt.seed, drop);
  rig.backend->set_substep_observer([h = handling.get()](plant::Machine& m, double dt) { h->observe(m, dt); });
  program = std::make_unique<sequences::FeederProgram>(recipe, *rig.image, *rig.io, rig.alarms, opt.trays);
  hooked = std::make_unique<HookedProgram>(*program);
  task = std::make_unique<firmware::CyclicTask>(firmware::TaskConfig{}, rig.clock, *rig.io, *hooked, rig.alarms,
                                                rig.meter);
}

void FeederSim::scan() {
  task->scan();
  if (after_scan) after_scan();
}

}  // namespace rowfeed::tools
