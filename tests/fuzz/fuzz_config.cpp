// Fuzz target: the configuration reader (common/: load_json_file, JsonReader) and every reader
// built on it. The input is written to a file and read with load_json_file, then given to each
// kind of configuration file in turn: symbols.json (hal::SymbolTable), sim.json (the sim
// backend's map, against the shipped symbols and world), machine.json, plant_models.json (the
// seedling and drop models, the analytic plug model's section), the dem plug model's params and
// the surrogate table, a recipe, a Modbus io_map, and plc.json through rig::ConfigFolder.
// A rejected input must throw rowfeed::ConfigError; any other exception escapes and aborts
// (a finding), as do crashes and the sanitizers' reports.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "common/config_error.hpp"
#include "common/json_reader.hpp"
#include "hal/modbus_tcp/io_map.hpp"
#include "hal/sim/sim_backend.hpp"
#include "hal/symbol_table.hpp"
#include "plant/dem/dem_plug_model.hpp"
#include "plant/dem/params.hpp"
#include "plant/machine.hpp"
#include "plant/world.hpp"
#include "rig/rig.hpp"
#include "sequences/recipe.hpp"

namespace fs = std::filesystem;
using namespace rowfeed;

namespace {

struct Fixture {
  fs::path dir;        // this process's scratch folder
  fs::path input;      // the input as a file
  fs::path folder;     // a copy of config/ whose plc.json is the input
  std::unique_ptr<rig::ConfigFolder> shipped;
  Fixture() {
    std::string tmpl = (fs::temp_directory_path() / "rowfeed-fuzz-config-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) std::abort();
    dir = tmpl;
    input = dir / "input.json";
    folder = dir / "config";
    fs::copy(fs::path(ROWFEED_SOURCE_DIR) / "config", folder, fs::copy_options::recursive);
    shipped = std::make_unique<rig::ConfigFolder>(rig::ConfigFolder::load((fs::path(ROWFEED_SOURCE_DIR) / "config").string()));
  }
  ~Fixture() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void write(const fs::path& p, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

// Runs one reader; ConfigError is a refusal, anything else propagates.
template <class F>
void refused_or_read(F&& f) {
  try {
    f();
  } catch (const ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return -1;  // config files are a few kB
  Fixture& fx = fixture();
  write(fx.input, data, size);
  nlohmann::json j;
  try {
    j = load_json_file(fx.input.string());
  } catch (const ConfigError&) {
    return 0;  // not JSON: every reader gets it through load_json_file and refuses it there
  }
  const std::string where = fx.input.string();
  refused_or_read([&] { JsonReader r(j, where); r.finish(); });
  refused_or_read([&] { (void)hal::SymbolTable::from_json(j, "symbols.json"); });
  refused_or_read([&] {
    auto world = rig::make_world(*fx.shipped, rig::WorldChoice{});
    hal::sim::SimBackend sim(fx.shipped->symbols, j, *world, "sim.json");
    if (sim.init().ok()) (void)sim.activate();
  });
  refused_or_read([&] { (void)plant::Machine::params_from_json(j, "machine.json"); });
  refused_or_read([&] { (void)plant::SeedlingModels::from_json(j, "plant_models.json"); });
  refused_or_read([&] {
    plant::PlugModelSource source = fx.shipped->plug_source;
    source.models = j;
    source.models_origin = "plant_models.json";
    (void)rig::plug_models().make("analytic", source);
  });
  refused_or_read([&] { (void)plant::dem::dem_params_from_json(j, "dem params"); });
  refused_or_read([&] { (void)plant::dem::SurrogateTable::from_json(j); });
  refused_or_read([&] { (void)sequences::Recipe::from_json(j, "recipe.json"); });
  refused_or_read([&] { (void)hal::modbus_tcp::IoMap::from_json(j, "io_map.json"); });
  refused_or_read([&] {
    write(fx.folder / "plc.json", data, size);
    (void)rig::ConfigFolder::load(fx.folder.string());
  });
  return 0;
}
