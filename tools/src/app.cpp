#include "app.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "plant/machine.hpp"

namespace rowfeed::tools {

void add_common_options(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--config-dir", o.config_dir, "folder with symbols.json, sim.json, machine.json")
      ->capture_default_str();
  cmd.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
}

void apply_log_level(const std::string& level) {
  // One logger per layer; libraries look theirs up by name.
  for (const char* layer : {"firmware", "hal", "plant", "sequences", "tools"}) {
    auto log = spdlog::get(layer);
    if (!log) log = spdlog::stderr_color_mt(layer);
    log->set_level(spdlog::level::from_str(level));
  }
}

std::string config_file(const CommonOptions& o, const std::string& name) {
  return (std::filesystem::path(o.config_dir) / name).string();
}

std::vector<std::string> feeder_axes() { return {"horizontal", "vertical", "spread"}; }

SimRig::SimRig(const CommonOptions& common, const Options& opt)
    : symbols(hal::SymbolTable::load(config_file(common, "symbols.json"))) {
  const std::string machine_path = config_file(common, "machine.json");
  auto params = plant::Machine::params_from_json(rowfeed::load_json_file(machine_path), machine_path);
  backend = std::make_unique<hal::sim::SimBackend>(
      symbols, rowfeed::load_json_file(config_file(common, "sim.json")), params, opt.tray_cells,
      opt.trays, opt.seed);
  for (const auto& f : opt.faults) backend->machine().inject(plant::FaultSpec::parse(f));
  if (auto s = backend->init(); !s.ok()) throw rowfeed::ConfigError("sim backend: " + s.message);
  if (auto s = backend->activate(); !s.ok()) throw rowfeed::ConfigError("sim backend: " + s.message);
  image = std::make_unique<firmware::ProcessImage>(symbols);
  io = std::make_unique<firmware::IoBinding>(*backend, *image, feeder_axes());
}

}  // namespace rowfeed::tools
