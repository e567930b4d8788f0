#pragma once
/// \file Shorthand for a step's actions: entry, active (every scan), exit; any may be empty.
#include <functional>

#include "firmware/step_chain.hpp"

namespace rowfeed::sequences {

inline firmware::StepActions act(std::function<void()> entry, std::function<void()> active = {},
                                 std::function<void()> exit = {}) {
  firmware::StepActions a;
  a.entry = std::move(entry);
  a.active = std::move(active);
  a.exit = std::move(exit);
  return a;
}

}  // namespace rowfeed::sequences
