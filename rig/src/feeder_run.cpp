#include "rig/feeder_run.hpp"

namespace rowfeed::rig {

FeederRun::FeederRun(const ConfigFolder& config, const FeederRunOptions& opt)
    : rig(config, opt.world, opt.backend),
      recipe(opt.recipe_file.empty() ? sequences::Recipe::for_tray(config.dir, opt.world.tray_cells)
                                     : sequences::Recipe::load(opt.recipe_file)),
      trays(opt.world.trays) {
  if (opt.rate_per_min > 0) recipe.rate_per_min = opt.rate_per_min;
  program = std::make_unique<sequences::FeederProgram>(recipe, rig.image(), rig.io(), rig.alarms(), trays);
  hooked = std::make_unique<HookedProgram>(*program);
  task = std::make_unique<firmware::CyclicTask>(rig.make_task(*hooked));
  if (rig.sim()) backdoor = std::make_unique<hal::sim::SimBackdoor>(*rig.sim());
}

void FeederRun::scan() {
  task->scan();
  if (after_scan) after_scan();
}

}  // namespace rowfeed::rig
