#pragma once
/// \file Plug models by name: each model registers a factory, the composition root (the rig)
/// asks for the one a run names. plant/ registers "analytic"; plant/dem registers "dem" and
/// "surrogate" (plant::dem::register_plug_models). A fourth model is one more add() call.
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "plant/plug_model.hpp"

namespace rowfeed::plant {

/// What a plug model may be built from.
struct PlugModelSource {
  nlohmann::json models = nlohmann::json::object();  ///< config/plant_models.json ({} when absent)
  std::string models_origin = "plant_models.json";   ///< its name in messages
  std::string data_dir;     ///< folder of fitted tables (the repo's data/)
  std::string params_file;  ///< a model's own parameter file (--dem-params); empty: its defaults
  /// A model's own parameters given inline (a sweep's dem.* factors), merged over the file's
  /// (JSON merge patch); {}: none.
  nlohmann::json params = nlohmann::json::object();
};

class PlugModelRegistry {
 public:
  using Factory = std::function<std::unique_ptr<PlugModel>(const PlugModelSource&)>;
  /// `takes_params`: whether the model reads PlugModelSource::params_file.
  void add(std::string name, std::string summary, bool takes_params, Factory make);
  /// Throws ConfigError naming the known models on an unknown name, and when a params file is
  /// given to a model that takes none.
  std::unique_ptr<PlugModel> make(std::string_view name, const PlugModelSource& source) const;
  std::vector<std::string> names() const;
  /// "analytic (…), dem (…), surrogate (…)" for help texts.
  std::string summary() const;

 private:
  struct Entry {
    std::string name, summary;
    bool takes_params = false;
    Factory make;
  };
  std::vector<Entry> entries_;
};

/// Registers "analytic" (AnalyticPlugModel with plant_models.json's "analytic_plug").
void register_analytic_plug_model(PlugModelRegistry& registry);

}  // namespace rowfeed::plant
