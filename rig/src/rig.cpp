#include "rig/rig.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "common/config_error.hpp"
#include "common/json_reader.hpp"
#include "hal/modbus_tcp/modbus_backend.hpp"
#include "plant/dem/dem_plug_model.hpp"
#include "plant/fault.hpp"

namespace rowfeed::rig {

namespace {

nlohmann::json optional_file(const std::string& path) {
  return std::filesystem::exists(path) ? load_json_file(path) : nlohmann::json::object();
}

// plc.json: {"scan_period_ms": 1, "watchdog_ms": 150}; absent keys keep TaskConfig's defaults.
firmware::TaskConfig task_config(const nlohmann::json& j, const std::string& origin) {
  firmware::TaskConfig t;
  double period_ms = hal::to_seconds(t.period) * 1e3, watchdog_ms = hal::to_seconds(t.watchdog) * 1e3;
  JsonReader r(j, origin);
  // 0.1 ms .. 1 s: the periods a PLC's cyclic task is set to (the plant's sub-step: sim.json).
  r.read("scan_period_ms", period_ms, 0.1, 1000.0, "ms");
  r.read("watchdog_ms", watchdog_ms, 0.1, 1000.0, "ms");
  r.finish();
  t.period = hal::from_seconds(period_ms * 1e-3);
  t.watchdog = hal::from_seconds(watchdog_ms * 1e-3);
  return t;
}

// The plant-server's world rebuilt for this run; refused when it cannot be the run's world.
std::unique_ptr<RemoteWorld> connect_plant_server(const WorldChoice& world, const BackendChoice& backend) {
  if (!backend.lockstep)
    throw ConfigError("--hal modbus: a run scored by the plant-server needs --lockstep (the plant steps once per scan)");
  if (world.on_pick)
    throw ConfigError("--picks: the picks are decided inside the plant-server; record them with --hal sim");
  if (!world.plug_params_file.empty())
    throw ConfigError("--dem-params: the plant-server reads its own (plant-server --dem-params)");
  auto remote = std::make_unique<RemoteWorld>(backend.endpoint, backend.connect_timeout_s);
  const RemoteWorld::Served s = remote->served();
  if (!s.lockstep)
    throw ConfigError("--hal modbus: the plant-server at " + backend.endpoint +
                      " runs on its wall clock; start it with --lockstep");
  if (s.plug != world.plug)
    throw ConfigError("--plug " + world.plug + ": the plant-server at " + backend.endpoint + " decides picks with '" +
                      s.plug + "' (start it with --plug " + world.plug + ", or pass --plug " + s.plug + ")");
  if (backend.keep_plant_world) {
    if (s.seed != world.seed || s.trays != world.trays || s.tray_cells != world.tray_cells)
      throw ConfigError("--hal modbus: the plant-server at " + backend.endpoint + " serves " + std::to_string(s.trays) +
                        " tray(s) of " + std::to_string(s.tray_cells) + " cells, seed " + std::to_string(s.seed) +
                        ": not the world this warm start left (" + std::to_string(world.trays) + " of " +
                        std::to_string(world.tray_cells) + ", seed " + std::to_string(world.seed) + ")");
  } else {
    remote->reset(world.tray_cells, world.trays, world.seed);
  }
  return remote;
}

}  // namespace

ConfigFolder ConfigFolder::load(const std::string& dir, const std::string& shown_dir) {
  ConfigFolder c;
  c.dir = dir;
  c.shown_dir = shown_dir.empty() ? dir : shown_dir;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw ConfigError(c.shown_dir + (std::filesystem::exists(dir, ec) ? ": is not a folder (the configuration folder)"
                                                                      : ": no such configuration folder"));
  c.symbols = hal::SymbolTable::load(c.file("symbols.json"));
  c.sim_map = load_json_file(c.file("sim.json"));
  const std::string machine = c.file("machine.json");
  c.machine = plant::Machine::params_from_json(load_json_file(machine), machine);
  const std::string models = c.file("plant_models.json");
  c.plug_source.models = optional_file(models);
  c.plug_source.models_origin = models;
  c.plug_source.data_dir = (std::filesystem::path(dir) / ".." / "data").string();
  c.seedlings = plant::SeedlingModels::from_json(c.plug_source.models, models);
  const std::string plc = c.file("plc.json");
  c.task = task_config(optional_file(plc), plc);
  return c;
}

std::string ConfigFolder::file(const std::string& name) const { return (std::filesystem::path(dir) / name).string(); }

std::string ConfigFolder::shown(const std::string& name) const {
  return (std::filesystem::path(shown_dir) / name).string();
}

const plant::PlugModelRegistry& plug_models() {
  static const plant::PlugModelRegistry registry = [] {
    plant::PlugModelRegistry r;
    plant::register_analytic_plug_model(r);
    plant::dem::register_plug_models(r);
    return r;
  }();
  return registry;
}

std::unique_ptr<plant::World> make_world(const ConfigFolder& config, const WorldChoice& choice,
                                         std::unique_ptr<plant::PlugModel> plug) {
  if (!plug) {
    plant::PlugModelSource source = config.plug_source;
    source.params_file = choice.plug_params_file;
    plug = plug_models().make(choice.plug, source);
  }
  if (choice.on_pick) plug = std::make_unique<plant::ObservedPlugModel>(std::move(plug), choice.on_pick);
  plant::WorldOptions w{choice.tray_cells, choice.trays, choice.seed, {}};
  for (const auto& f : choice.faults) w.faults.push_back(plant::FaultSpec::parse(f));
  return std::make_unique<plant::World>(config.machine, config.seedlings, std::move(plug), w);
}

Rig::Rig(const ConfigFolder& config, const WorldChoice& world, const BackendChoice& backend,
         std::unique_ptr<plant::PlugModel> plug)
    : config_(config) {
  if (backend.hal == "sim") {
    world_ = make_world(config, world, std::move(plug));
    sim_ = std::make_unique<hal::sim::SimBackend>(config.symbols, config.sim_map, *world_, config.file("sim.json"));
    if (auto s = sim_->init(); !s.ok()) throw ConfigError("sim backend: " + s.message);
    if (auto s = sim_->activate(); !s.ok()) throw ConfigError("sim backend: " + s.message);
    backend_ = sim_.get();
  } else if (backend.hal == "modbus") {
    if (!world.faults.empty())
      throw ConfigError("--fault: plant faults are injected on the plant-server, not over Modbus");
    if (backend.plant_server) remote_ = connect_plant_server(world, backend);
    // Messages (HAL_FAULT among them) name the map as the user gave it, or the default in the
    // config folder as the user gave that.
    const std::string map_path = backend.io_map.empty() ? config.file("io_map.json") : backend.io_map;
    const std::string map_shown = backend.io_map.empty() ? config.shown("io_map.json") : backend.io_map;
    modbus_ = std::make_unique<hal::modbus_tcp::ModbusBackend>(
        config.symbols, hal::modbus_tcp::IoMap::load(map_path), hal::modbus_tcp::Endpoint::parse(backend.endpoint),
        backend.lockstep, map_shown);
    if (auto s = modbus_->init(); s.error == hal::ErrorKind::config) throw ConfigError(s.message);
    // The server may still be starting: retry the first connection for a while.
    const auto give_up =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(backend.connect_timeout_s);
    hal::Status s = modbus_->activate();
    while (!s.ok() && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      modbus_->deactivate();
      s = modbus_->activate();
    }
    if (!s.ok()) throw std::runtime_error("modbus backend: " + s.message);
    if (backend.lockstep) {
      // One read before the task starts: the server's period against ours (plc.json).
      modbus_->read(hal::Duration{}, config.task.period);
      if (modbus_->status().error == hal::ErrorKind::config) throw ConfigError(modbus_->status().message);
    }
    backend_ = modbus_.get();
  } else {
    throw ConfigError("--hal: unknown backend '" + backend.hal + "' (sim, modbus)");
  }
  image_ = std::make_unique<firmware::ProcessImage>(config.symbols);
  io_ = std::make_unique<firmware::IoBinding>(*backend_, *image_, feeder_axes());
}

Rig::~Rig() = default;

std::optional<PlantReport> Rig::plant_report() {
  if (remote_) return remote_->report();
  if (!world_) return std::nullopt;
  PlantReport p;
  p.score = world_->score();
  p.rows_decided = world_->handling().rows_decided();
  p.cells = world_->handling().cells();
  p.places = world_->handling().places();
  p.substeps = sim_->substeps();
  const auto& st = sim_->state();
  p.horizontal = {st.horizontal.lost_steps, st.horizontal.position_mm};
  p.vertical = {st.vertical.lost_steps, st.vertical.position_mm};
  p.spread = {st.spread.lost_steps, st.spread.position_mm};
  return p;
}

firmware::CyclicTask Rig::make_task(firmware::Program& program) {
  return firmware::CyclicTask(config_.task, *clock_, *io_, program, alarms_, *meter_);
}

void Rig::restart_controller() {
  if (!sim_) throw std::logic_error("restart_controller: only the sim backend's machine outlives its controller here");
  io_.reset();
  image_ = std::make_unique<firmware::ProcessImage>(config_.symbols);
  io_ = std::make_unique<firmware::IoBinding>(*backend_, *image_, feeder_axes());
  alarms_ = firmware::AlarmList{};
}

std::vector<std::string> feeder_axes() { return {"horizontal", "vertical", "spread"}; }

}  // namespace rowfeed::rig
