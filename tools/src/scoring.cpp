#include "scoring.hpp"

#include <filesystem>

#include "cycle_run.hpp"
#include "plant/seedlings.hpp"

namespace rowfeed::tools {

Scoring::Scoring(const CommonOptions& common, std::uint64_t seed, hal::sim::SimBackend& backend) {
  const std::string path = config_file(common, "plant_models.json");
  const nlohmann::json models =
      std::filesystem::exists(path) ? rowfeed::load_json_file(path) : nlohmann::json::object();
  plant::SeedlingPopulation population;
  if (models.contains("seedlings"))
    population = plant::SeedlingPopulation::from_json(models["seedlings"], path + ": seedlings");
  plant::DropParams drop;
  if (models.contains("drop")) drop = plant::DropParams::from_json(models["drop"], path + ": drop");
  plug_ = make_plug_model(common, "analytic");
  handling_ = std::make_unique<plant::SeedlingHandling>(*plug_, population, seed, drop);
  backend.set_substep_observer([h = handling_.get()](plant::Machine& m, double dt) { h->observe(m, dt); });
}

nlohmann::json Scoring::to_json() const {
  const plant::Score s = handling_->score();
  nlohmann::json j;
  j["score"] = {{"cells", s.cells},           {"seedlings", s.seedlings}, {"not_picked", s.not_picked},
                {"broken", s.broken},         {"missed_cup", s.missed_cup}, {"success", s.success},
                {"rows_decided", handling_->rows_decided()}};
  auto& cells = j["cells"] = nlohmann::json::array();
  for (const auto& c : handling_->cells())
    cells.push_back({{"tray", c.tray},
                     {"row", c.row},
                     {"column", c.column},
                     {"fate", plant::to_string(c.fate)},
                     {"lifted", c.pick.lifted},
                     {"broken", c.pick.broken},
                     {"mass_lost_fraction", c.pick.mass_lost_fraction},
                     {"pull_out_force_n", c.pick.pull_out_force_n},
                     {"grip_force_n", c.pick.grip_force_n},
                     {"release_speed_mm_s", c.pick.release_speed_mm_s},
                     {"release_delay_s", c.pick.release_delay_s},
                     {"stuck_on_needles", c.pick.stuck_on_needles},
                     {"landing_error_mm", c.landing_error_mm},
                     {"swing_deg", c.swing_deg}});
  return j;
}

}  // namespace rowfeed::tools
