#include "tools/reports/scoring.hpp"


namespace rowfeed::tools {

nlohmann::json score_json(const plant::World& world) {
  const plant::SeedlingHandling& handling = world.handling();
  const plant::Score s = handling.score();
  nlohmann::json j;
  j["score"] = {{"cells", s.cells},           {"seedlings", s.seedlings}, {"not_picked", s.not_picked},
                {"broken", s.broken},         {"missed_cup", s.missed_cup}, {"success", s.success},
                {"rows_decided", handling.rows_decided()}};
  auto& cells = j["cells"] = nlohmann::json::array();
  for (const auto& c : handling.cells())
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
