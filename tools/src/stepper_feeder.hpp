#pragma once
/// \file A feeder run the tools drive scan by scan: the FeederProgram on a SimRig with the
/// plant's seedling scoring, composed as cycle_run.cpp does, but not started and not run.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app.hpp"
#include "hal/sim/backdoor.hpp"
#include "plant/plug_model.hpp"
#include "plant/seedling_handling.hpp"
#include "plant/seedlings.hpp"
#include "sequences/feeder.hpp"
#include "sequences/recipe.hpp"

namespace rowfeed::tools {

/// One scan's program with a hook: `before` runs after the inputs were read and before the
/// feeder's logic (where a one-scan write of an input takes effect).
class HookedProgram final : public firmware::Program {
 public:
  explicit HookedProgram(sequences::FeederProgram& inner) : inner_(inner) {}
  void update(hal::Duration now, hal::Duration period) override {
    if (before) before();
    before = nullptr;
    inner_.update(now, period);
  }
  void on_fault(hal::Duration now) override { inner_.on_fault(now); }
  std::function<void()> before;

 private:
  sequences::FeederProgram& inner_;
};

struct FeederSimOptions {
  int tray_cells = 72;
  int trays = 1;
  std::uint64_t seed = 1;
  double rate_per_min = 0;  ///< 0: the recipe's
  std::vector<std::string> faults;
  std::string plug = "analytic";  ///< make_plug_model() name
  std::string recipe_file;        ///< empty: config/recipes/tray<N>.json
};

/// Members in build order; each refers to earlier ones.
struct FeederSim {
  FeederSim(const CommonOptions& common, const FeederSimOptions& opt);
  SimRig rig;
  sequences::Recipe recipe;
  plant::SeedlingPopulation population;
  std::unique_ptr<plant::PlugModel> plug;
  std::unique_ptr<plant::SeedlingHandling> handling;
  std::unique_ptr<sequences::FeederProgram> program;
  std::unique_ptr<HookedProgram> hooked;
  std::unique_ptr<firmware::CyclicTask> task;
  hal::sim::SimBackdoor backdoor;
  int trays = 1;
  /// Called after every scan (traces).
  std::function<void()> after_scan;
  void scan();
  /// Simulated time of the last scan (the clock already shows the next deadline); 0 before any.
  hal::Duration last_scan_time() const {
    return task->stats().scans > 0 ? task->next_deadline() - task->config().period : hal::Duration{};
  }
};

}  // namespace rowfeed::tools
