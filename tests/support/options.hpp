#pragma once
// Options every test that builds a rig or a tool session starts from: the repo's config
// folder, logging off.
#include "tools/cli/app.hpp"
#include "support/config.hpp"

namespace rowfeed::test {

inline tools::CommonOptions common() {
  tools::CommonOptions c;
  c.config_dir = ROWFEED_SOURCE_DIR "/config";
  c.log_level = "off";
  return c;
}

}  // namespace rowfeed::test
