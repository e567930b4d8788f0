// Messages name configuration files as the user gave them: --io-map as passed, the default
// map in the config folder as --config-dir gave it, and "config" (the repo's folder) for the
// built-in default, whose absolute path is the build machine's.
#include <catch2/catch.hpp>

#include <stdexcept>
#include <string>

#include "tools/cli/app.hpp"
#include "rig/rig.hpp"

using namespace rowfeed;

namespace {

tools::CommonOptions parsed(const std::string& args) {
  tools::CommonOptions o;
  CLI::App app;
  tools::add_common_options(app, o);
  app.parse("rowfeed " + args, true);
  return o;
}

// The message of a modbus rig that cannot reach its server (nothing listens on port 1).
std::string unreachable(const rig::ConfigFolder& config, const std::string& io_map) {
  rig::BackendChoice b;
  b.hal = "modbus";
  b.endpoint = "127.0.0.1:1";
  b.io_map = io_map;
  b.connect_timeout_s = 0.0;
  try {
    rig::Rig r(config, rig::WorldChoice{}, b);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("the config folder in messages: the built-in default as config/, a given one as given") {
  CHECK(tools::shown_config_dir(parsed("")) == "config");
  CHECK(tools::shown_config_file(parsed(""), "io_map.json") == "config/io_map.json");
  CHECK(tools::shown_config_dir(parsed("--config-dir my/cfg")) == "my/cfg");
  CHECK(tools::shown_config_file(parsed("--config-dir my/cfg"), "io_map.json") == "my/cfg/io_map.json");
  // Given explicitly, even the default's own path is shown as the user typed it.
  CHECK(tools::shown_config_dir(parsed("--config-dir " ROWFEED_CONFIG_DIR)) == ROWFEED_CONFIG_DIR);
}

TEST_CASE("the modbus backend's messages name the I/O map as the user gave it") {
  const rig::ConfigFolder config = rig::ConfigFolder::load(ROWFEED_SOURCE_DIR "/config", "config");
  CHECK(config.shown("io_map.json") == "config/io_map.json");
  CHECK(unreachable(config, "") == "modbus backend: config/io_map.json: cannot reach 127.0.0.1:1");
  const std::string given = ROWFEED_SOURCE_DIR "/config/io_map_s7_200_smart.json";
  const std::string msg = unreachable(config, given);
  CHECK(msg.find(given + ": ") != std::string::npos);
  // Without a name to show, messages name the folder the files were read from.
  CHECK(rig::ConfigFolder::load(ROWFEED_SOURCE_DIR "/config").shown("io_map.json") ==
        ROWFEED_SOURCE_DIR "/config/io_map.json");
}
