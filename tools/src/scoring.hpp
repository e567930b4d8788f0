#pragma once
/// \file Seedling scoring attached to a simulated machine (SeedlingHandling on the sim
/// backend's sub-step observer), shared by `rowfeed run` and `rowfeed plant-server` so that
/// the two report the same JSON for the same run.
#include <cstdint>
#include <memory>

#include <nlohmann/json.hpp>

#include "app.hpp"
#include "plant/plug_model.hpp"
#include "plant/seedling_handling.hpp"

namespace rowfeed::tools {

class Scoring {
 public:
  /// Plug model "analytic" with config/plant_models.json; observes `backend` from now on.
  Scoring(const CommonOptions& common, std::uint64_t seed, hal::sim::SimBackend& backend);
  plant::Score score() const { return handling_->score(); }
  int rows_decided() const { return handling_->rows_decided(); }
  /// {"score": {cells, seedlings, not_picked, broken, missed_cup, success},
  ///  "cells": [{tray, row, column, fate, landing_error_mm, swing_deg, ...}]}; doubles
  ///  round-trip exactly, so two runs compare bit for bit as text.
  nlohmann::json to_json() const;

 private:
  std::unique_ptr<plant::PlugModel> plug_;
  std::unique_ptr<plant::SeedlingHandling> handling_;
};

}  // namespace rowfeed::tools
