#include "plant/seedlings.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

std::uint64_t Random::next() {
  std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Random::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

double Random::normal() {
  // Box-Muller, one value per call (the second is dropped to keep calls independent).
  double u1 = uniform();
  if (u1 < 1e-300) u1 = 1e-300;
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

std::uint64_t Random::derive(std::uint64_t seed, std::uint64_t i) {
  Random r(seed ^ (0xD1B54A32D192ED03ull * (i + 1)));
  r.next();
  return r.next();
}

SeedlingPopulation SeedlingPopulation::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"empty_fraction", "moisture_mean_pct", "moisture_sd_pct", "height_mean_mm", "height_sd_mm",
                      "root_binding_sd", "poor_root_fraction", "poor_root_min", "poor_root_max", "offset_sd_mm"});
  SeedlingPopulation p;
  r.read("empty_fraction", p.empty_fraction, 0, 1);
  r.read("moisture_mean_pct", p.moisture_mean_pct, 5, 90);
  r.read("moisture_sd_pct", p.moisture_sd_pct, 0, 30);
  r.read("height_mean_mm", p.height_mean_mm, 5, 200);
  r.read("height_sd_mm", p.height_sd_mm, 0, 50);
  r.read("root_binding_sd", p.root_binding_sd, 0, 1);
  r.read("poor_root_fraction", p.poor_root_fraction, 0, 1);
  r.read("poor_root_min", p.poor_root_min, 0, 2);
  r.read("poor_root_max", p.poor_root_max, 0, 2);
  r.read("offset_sd_mm", p.offset_sd_mm, 0, 20);
  return p;
}

std::vector<Seedling> draw_seedlings(const TrayLayout& layout, const SeedlingPopulation& pop,
                                     std::uint64_t run_seed, std::uint64_t stream) {
  Random rng(Random::derive(run_seed, 1000 + stream));
  // One watering per tray: the tray's moisture, then each cell's scatter around it.
  const double tray_moisture = pop.moisture_mean_pct + pop.moisture_sd_pct * rng.normal();
  std::vector<Seedling> out(static_cast<std::size_t>(layout.rows * layout.columns));
  for (auto& s : out) {
    s.present = rng.uniform() >= pop.empty_fraction;
    s.moisture_pct = tray_moisture + 0.5 * pop.moisture_sd_pct * rng.normal();
    s.height_mm = std::max(5.0, pop.height_mean_mm + pop.height_sd_mm * rng.normal());
    if (rng.uniform() < pop.poor_root_fraction)
      s.root_binding = pop.poor_root_min + (pop.poor_root_max - pop.poor_root_min) * rng.uniform();
    else
      s.root_binding = std::max(0.05, 1.0 + pop.root_binding_sd * rng.normal());
    s.offset_x_mm = pop.offset_sd_mm * rng.normal();
    s.offset_y_mm = pop.offset_sd_mm * rng.normal();
    s.seed = rng.next();
  }
  return out;
}

}  // namespace rowfeed::plant
