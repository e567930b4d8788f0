#pragma once
/// \file The seedling score of a simulated world as JSON, shared by `rowfeed run` and
/// `rowfeed plant-server` so that the two report the same JSON for the same run.
#include <nlohmann/json.hpp>

#include "plant/world.hpp"

namespace rowfeed::tools {

/// {"score": {cells, seedlings, not_picked, broken, missed_cup, success, rows_decided},
///  "cells": [{tray, row, column, fate, landing_error_mm, swing_deg, ...}]}; doubles
///  round-trip exactly, so two runs compare bit for bit as text.
nlohmann::json score_json(const plant::World& world);

}  // namespace rowfeed::tools
