#pragma once
/// \file The rig: the one place where a run is put together. It reads the configuration folder
/// once, builds the simulated world (machine, seedlings, plug model, scoring) and chooses the
/// backend by configuration (`sim`: the world behind a SimBackend; `modbus`: a Modbus TCP
/// device or the plant-server), then the process image, the I/O binding, the alarm list, the
/// clock and the task's configuration. Programs (firmware/, sequences/) are handed its parts
/// by reference; tools/ only parse options and print.
///
/// A third backend: one more branch in Rig::Rig (make_backend in rig.cpp) and a name in
/// BackendChoice::kinds. A fourth plug model: one more PlugModelRegistry::add (plug_models()).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware/alarms.hpp"
#include "firmware/io_binding.hpp"
#include "firmware/process_image.hpp"
#include "firmware/task.hpp"
#include "hal/backend.hpp"
#include "hal/sim/sim_backend.hpp"
#include "hal/sim/sim_clock.hpp"
#include "hal/symbol_table.hpp"
#include "plant/machine.hpp"
#include "plant/pick_observer.hpp"
#include "plant/plug_registry.hpp"
#include "plant/world.hpp"
#include "rig/remote_world.hpp"

namespace rowfeed::hal::modbus_tcp {
class ModbusBackend;
}

namespace rowfeed::rig {

/// The configuration folder (config/), every file read and checked once.
struct ConfigFolder {
  std::string dir;
  /// The folder as messages name it: as the user gave it, or "config" for the built-in
  /// default (an absolute path of the machine the binary was built on would mean nothing
  /// to the reader). Files are read from `dir`.
  std::string shown_dir;
  hal::SymbolTable symbols;           ///< symbols.json
  nlohmann::json sim_map;             ///< sim.json: symbols -> plant signals
  plant::MachineParams machine;       ///< machine.json
  plant::SeedlingModels seedlings;    ///< plant_models.json: seedlings, drop
  plant::PlugModelSource plug_source; ///< plant_models.json and the data folder, for the plug models
  firmware::TaskConfig task;          ///< plc.json: scan period, watchdog (defaults when absent)

  /// Throws ConfigError naming the file and key.
  static ConfigFolder load(const std::string& dir, const std::string& shown_dir = "");
  std::string file(const std::string& name) const;
  /// `name` in the folder as messages name it (shown_dir).
  std::string shown(const std::string& name) const;
};

/// The plug models this build knows: analytic, dem, surrogate.
const plant::PlugModelRegistry& plug_models();

/// What the world of a run is.
struct WorldChoice {
  int tray_cells = 72;
  int trays = 1;
  std::uint64_t seed = 1;
  std::vector<std::string> faults;  ///< "NAME:KIND[@SECONDS]"
  std::string plug = "analytic";    ///< a plug_models() name
  std::string plug_params_file;     ///< the plug model's own parameters (dem only)
  plant::PickObserver on_pick;      ///< told of every decided cell (cycletest --picks)
};

/// The world alone (the plant-server's, or a rig's with the sim backend). `plug`: a model of
/// the caller's instead of the one choice.plug names (tests).
std::unique_ptr<plant::World> make_world(const ConfigFolder& config, const WorldChoice& choice,
                                         std::unique_ptr<plant::PlugModel> plug = nullptr);

/// Which backend, and how to reach it.
struct BackendChoice {
  static constexpr const char* kinds[] = {"sim", "modbus"};
  std::string hal = "sim";
  std::string endpoint = "127.0.0.1:1502";  ///< modbus: HOST:PORT
  std::string io_map;                       ///< modbus: map file (empty: config/io_map.json)
  bool lockstep = false;                    ///< modbus: the server's plant steps once per scan
  double connect_timeout_s = 5.0;           ///< modbus: retry the first connection this long
  /// modbus: the server is `rowfeed plant-server --lockstep`. Before the link opens its world
  /// is rebuilt for this run (seed, trays, tray type) through its back door (remote_world.hpp),
  /// and plant_report() reads what it did. Its plug model must be the run's.
  bool plant_server = false;
  /// plant_server: connect to the server's world as it is (a warm restart of a production
  /// run), checking that it is the run's, instead of rebuilding it.
  bool keep_plant_world = false;
};

class Rig {
 public:
  /// Throws ConfigError on bad configuration; std::runtime_error when a modbus server cannot
  /// be reached within the timeout.
  /// `plug`: as make_world's.
  Rig(const ConfigFolder& config, const WorldChoice& world, const BackendChoice& backend = {},
      std::unique_ptr<plant::PlugModel> plug = nullptr);
  ~Rig();
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;

  const ConfigFolder& config() const { return config_; }
  const firmware::TaskConfig& task_config() const { return config_.task; }
  hal::Backend& backend() { return *backend_; }
  /// The sim backend and its world; nullptr with another backend (the world is elsewhere).
  hal::sim::SimBackend* sim() { return sim_.get(); }
  plant::World* world() { return world_.get(); }
  hal::modbus_tcp::ModbusBackend* modbus() { return modbus_.get(); }
  /// What the plant did so far: from the sim world, or from the plant-server
  /// (BackendChoice::plant_server). Empty with any other device: the plant is out of reach.
  std::optional<PlantReport> plant_report();

  firmware::ProcessImage& image() { return *image_; }
  const firmware::ProcessImage& image() const { return *image_; }
  firmware::IoBinding& io() { return *io_; }
  firmware::AlarmList& alarms() { return alarms_; }
  const firmware::AlarmList& alarms() const { return alarms_; }
  /// The simulated clock and a fixed-cost meter unless use_clock() gave others.
  hal::Clock& clock() { return *clock_; }
  firmware::ExecutionMeter& meter() { return *meter_; }
  /// Real-time pacing: a wall clock and a meter that reads it (both outlive the rig's task).
  void use_clock(hal::Clock& clock, firmware::ExecutionMeter& meter) {
    clock_ = &clock;
    meter_ = &meter;
  }
  /// A task for `program` on this rig's clock, binding and alarms, at the configured period.
  firmware::CyclicTask make_task(firmware::Program& program);
  /// The controller's program restarts on the same machine (sim backend): the process
  /// image, the binding and the alarm list start afresh; the I/O keeps its last outputs and
  /// a move in progress ends where it was going until the new program writes (as the
  /// plant-server's machine does when its client is killed). The world and the clock go on.
  /// Programs and tasks of the old controller must be gone.
  void restart_controller();

 private:
  ConfigFolder config_;
  std::unique_ptr<plant::World> world_;
  std::unique_ptr<hal::sim::SimBackend> sim_;
  std::unique_ptr<RemoteWorld> remote_;
  std::unique_ptr<hal::modbus_tcp::ModbusBackend> modbus_;
  hal::Backend* backend_ = nullptr;
  hal::sim::SimClock sim_clock_;
  firmware::FixedCostMeter fixed_meter_;
  hal::Clock* clock_ = &sim_clock_;
  firmware::ExecutionMeter* meter_ = &fixed_meter_;
  std::unique_ptr<firmware::ProcessImage> image_;
  std::unique_ptr<firmware::IoBinding> io_;
  firmware::AlarmList alarms_;
};

/// The axes every program of the feeder uses.
std::vector<std::string> feeder_axes();

}  // namespace rowfeed::rig
