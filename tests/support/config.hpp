#pragma once
// The repo's configuration folder, read once, for tests that build a rig.
#include "rig/rig.hpp"

namespace rowfeed::test {

inline const rig::ConfigFolder& config() {
  static const rig::ConfigFolder c = rig::ConfigFolder::load(ROWFEED_SOURCE_DIR "/config");
  return c;
}

}  // namespace rowfeed::test
