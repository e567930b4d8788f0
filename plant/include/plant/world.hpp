#pragma once
/// \file The simulated world of one run: the machine, the seedlings in its trays, the plug
/// model that decides every pick, and the scoring, built once from configuration. The sim
/// backend advances it; nothing else attaches to the machine.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/fault.hpp"
#include "plant/machine.hpp"
#include "plant/plug_model.hpp"
#include "plant/seedling_handling.hpp"
#include "plant/seedlings.hpp"

namespace rowfeed::plant {

/// The seedling and drop models of config/plant_models.json ("seedlings", "drop"; the plug
/// models read their own sections).
struct SeedlingModels {
  SeedlingPopulation population;
  DropParams drop;
  /// Keys absent keep their defaults; throws ConfigError naming origin and key.
  static SeedlingModels from_json(const nlohmann::json& models, const std::string& origin);
};

struct WorldOptions {
  int tray_cells = 72;  ///< 72 | 105 | 128
  int trays = 1;        ///< trays in the magazine; the first starts indexed under the arm
  std::uint64_t seed = 1;  ///< the run's one seed: bounce, noise, seedlings
  std::vector<FaultSpec> faults;
};

class World {
 public:
  World(MachineParams machine, SeedlingModels models, std::unique_ptr<PlugModel> plug,
        const WorldOptions& options);
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// One plant sub-step of dt_s: the machine moves, then the seedlings on it.
  const MachineState& step(double dt_s, const MachineCommands& commands) {
    const MachineState& s = machine_.step(dt_s, commands);
    handling_.observe(machine_, dt_s);
    return s;
  }
  /// The second half of step(): the seedlings follow the machine's last sub-step.
  void observe(double dt_s) { handling_.observe(machine_, dt_s); }
  /// step(dt, commands) would change nothing but the clock (Machine::quiescent, no pick or carry).
  bool quiescent(const MachineCommands& commands) const {
    return handling_.idle() && machine_.quiescent(commands);
  }
  /// n sub-steps of dt_s while quiescent(): the clocks move, nothing else.
  void idle(double dt_s, int n) {
    machine_.idle(dt_s, n);
    handling_.idle(dt_s, n);
  }

  Machine& machine() { return machine_; }
  const Machine& machine() const { return machine_; }
  const SeedlingHandling& handling() const { return handling_; }
  PlugModel& plug() { return *plug_; }
  Score score() const { return handling_.score(); }
  const WorldOptions& options() const { return options_; }

 private:
  WorldOptions options_;
  std::unique_ptr<PlugModel> plug_;
  Machine machine_;
  SeedlingHandling handling_;
};

}  // namespace rowfeed::plant
