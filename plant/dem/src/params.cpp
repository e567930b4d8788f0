#include "plant/dem/params.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"

namespace rowfeed::plant::dem {

CellGeometry CellGeometry::for_tray(int cells) {
  switch (cells) {
    case 72: return {42.0, 18.5, 44.0};   // HU et al. 2022 §2 (measured plug)
    case 105: return {35.0, 15.5, 40.0};  // pitch 37 mm, 40 mm tray (TIAN et al. 2023): own numbers
    case 128: return {30.0, 13.0, 40.0};  // pitch 32 mm, 40 mm tray (TIAN et al. 2023): own numbers
    default:
      throw rowfeed::ConfigError("dem: tray_cells: expected 72, 105 or 128, got " +
                                      std::to_string(cells));
  }
}

double CellGeometry::volume_mm3() const {
  const double a1 = top_mm * top_mm, a2 = bottom_mm * bottom_mm;
  return depth_mm / 3.0 * (a1 + a2 + std::sqrt(a1 * a2));
}

double DemParams::r_min_mm(const CellGeometry& cell) const {
  if (radius_min_mm > 0) return radius_min_mm;
  const double k = radius_ratio;
  // Mean r^3 of r uniform in [a, k a] is a^3 (k^4 - 1) / (4 (k - 1)).
  const double mean_r3 = k == 1.0 ? 1.0 : (k * k * k * k - 1.0) / (4.0 * (k - 1.0));
  const double v = expected_solid_fraction * cell.volume_mm3() /
                   (std::max(target_particles, 1) * 4.0 / 3.0 * std::numbers::pi * mean_r3);
  return std::cbrt(v);
}

double DemParams::moisture_factor(double moisture_pct) const {
  const double u = (moisture_pct - moisture_optimum_pct) / moisture_span_pct;
  return std::max(moisture_floor, 1.0 - u * u);
}

double DemParams::wall_pull_off_effective_n(double root_binding) const {
  const double f = wall_pull_off_root_free_fraction;
  return wall_pull_off_n * (f + (1.0 - f) * std::max(root_binding, 0.0));
}

double rayleigh_time_s(double radius_m, const Material& m) {
  return std::numbers::pi * radius_m * std::sqrt(m.density_kg_m3 / m.shear_modulus_pa) /
         (0.1631 * m.poisson + 0.8766);
}

namespace {

void read_material(JsonReader& r, const char* key, Material& m) {
  auto o = r.sub(key);
  if (!o) return;
  o->check_keys({"shear_modulus_pa", "poisson", "density_kg_m3"});
  o->read("shear_modulus_pa", m.shear_modulus_pa, 1e3, 1e12, "Pa");
  o->read("poisson", m.poisson, 0.0, 0.499);
  o->read("density_kg_m3", m.density_kg_m3, 1.0, 1e5, "kg/m^3");
}

void read_pair(JsonReader& r, const char* key, PairCoefficients& c) {
  auto o = r.sub(key);
  if (!o) return;
  o->check_keys({"restitution", "friction", "rolling_friction", "cohesion_j_m3"});
  o->read("restitution", c.restitution, 0.01, 0.99);
  o->read("friction", c.friction, 0.0, 5.0);
  o->read("rolling_friction", c.rolling_friction, 0.0, 1.0);
  o->read("cohesion_j_m3", c.cohesion_j_m3, 0.0, 1e8, "J/m^3");
}
}  // namespace

const char* engine_name(EngineKind k) { return k == EngineKind::fast ? "fast" : "reference"; }
const char* contact_law_name(ContactLaw k) {
  return k == ContactLaw::hysteretic ? "hysteretic" : "hertz";
}

DemParams dem_params_from_json(const nlohmann::json& j, const std::string& where) {
  DemParams p;
  JsonReader r(j, where);
  r.check_keys({"engine", "contact_law", "hysteretic", "particle", "needle", "cell", "particle_particle", "particle_needle",
              "particle_cell", "gravity_m_s2", "target_particles", "radius_ratio",
              "radius_min_mm", "expected_solid_fraction", "dt_fraction_of_rayleigh", "dt_s", "fill_dt_fraction_of_rayleigh", "inertia_scale", "rotational_inertia_scale",
              "skin_mm", "fill_fall_s", "fill_rest_s", "fill_overfill", "bond_gap_factor",
              "bond_probability", "bond_radius_factor", "bond_modulus_pa", "bond_shear_ratio",
              "bond_tensile_pa", "bond_shear_pa", "bond_damping_ratio", "wall_adhesion_j_m3", "wall_pull_off_n", "wall_pull_off_root_free_fraction", "moisture_optimum_pct",
              "moisture_span_pct", "moisture_floor", "broken_mass_fraction",
              "lifted_mass_fraction", "needle_offset_y_mm", "needle_length_mm", "drop_open_s", "drop_max_s", "lift_clearance_mm", "approach_clearance_mm"});
  read_material(r, "particle", p.particle);
  read_material(r, "needle", p.needle);
  read_material(r, "cell", p.cell);
  read_pair(r, "particle_particle", p.particle_particle);
  read_pair(r, "particle_needle", p.particle_needle);
  read_pair(r, "particle_cell", p.particle_cell);
  r.read("engine", p.engine, {{"reference", EngineKind::reference}, {"fast", EngineKind::fast}});
  r.read("contact_law", p.contact_law,
         {{"hertz", ContactLaw::hertz}, {"hysteretic", ContactLaw::hysteretic}});
  if (auto h = r.sub("hysteretic")) {
    h->check_keys({"k1_factor", "k2_over_k1", "damping_ratio", "dt_fraction_of_contact"});
    h->read("k1_factor", p.hysteretic.k1_factor, 1e-4, 1e3);
    // 0 (from the restitution) or a ratio >= 1: below 1 the unloading would create energy.
    h->read("k2_over_k1", p.hysteretic.k2_over_k1, 0.0, 1e4);
    if (p.hysteretic.k2_over_k1 != 0.0 && p.hysteretic.k2_over_k1 < 1.0)
      h->fail("k2_over_k1", "expected 0 (from the restitution) or >= 1, got " +
                                std::to_string(p.hysteretic.k2_over_k1));
    h->read("damping_ratio", p.hysteretic.damping_ratio, 0.0, 2.0);
    h->read("dt_fraction_of_contact", p.hysteretic.dt_fraction_of_contact, 0.001, 0.5);
  }
  r.read("gravity_m_s2", p.gravity_m_s2, 0.0, 100.0);
  r.read("target_particles", p.target_particles, 10, 200000);
  r.read("radius_ratio", p.radius_ratio, 1.0, 5.0);
  r.read("radius_min_mm", p.radius_min_mm, 0.0, 10.0);
  r.read("expected_solid_fraction", p.expected_solid_fraction, 0.2, 0.74);
  r.read("dt_fraction_of_rayleigh", p.dt_fraction_of_rayleigh, 0.001, 0.5);
  r.read("dt_s", p.dt_s, 0.0, 1e-3);
  r.read("fill_dt_fraction_of_rayleigh", p.fill_dt_fraction_of_rayleigh, 0.001, 0.5);
  r.read("inertia_scale", p.inertia_scale, 1.0, 100.0);
  r.read("rotational_inertia_scale", p.rotational_inertia_scale, 1.0, 100.0);
  r.read("skin_mm", p.skin_mm, 0.0, 10.0);
  r.read("fill_fall_s", p.fill_fall_s, 0.01, 5.0);
  r.read("fill_rest_s", p.fill_rest_s, 0.0, 5.0);
  r.read("fill_overfill", p.fill_overfill, 1.0, 4.0);
  r.read("bond_gap_factor", p.bond_gap_factor, 0.0, 1.0);
  r.read("bond_probability", p.bond_probability, 0.0, 1.0);
  r.read("bond_radius_factor", p.bond_radius_factor, 0.05, 2.0);
  r.read("bond_modulus_pa", p.bond_modulus_pa, 1.0, 1e10);
  r.read("bond_shear_ratio", p.bond_shear_ratio, 0.0, 10.0);
  r.read("bond_tensile_pa", p.bond_tensile_pa, 0.0, 1e9);
  r.read("bond_shear_pa", p.bond_shear_pa, 0.0, 1e9);
  r.read("bond_damping_ratio", p.bond_damping_ratio, 0.0, 2.0);
  r.read("wall_adhesion_j_m3", p.wall_adhesion_j_m3, 0.0, 1e9);
  r.read("wall_pull_off_n", p.wall_pull_off_n, 0.0, 10.0);
  r.read("wall_pull_off_root_free_fraction", p.wall_pull_off_root_free_fraction, 0.0, 1.0);
  r.read("moisture_optimum_pct", p.moisture_optimum_pct, 0.0, 100.0);
  r.read("moisture_span_pct", p.moisture_span_pct, 1.0, 200.0);
  r.read("moisture_floor", p.moisture_floor, 0.0, 1.0);
  r.read("broken_mass_fraction", p.broken_mass_fraction, 0.0, 1.0);
  r.read("lifted_mass_fraction", p.lifted_mass_fraction, 0.0, 1.0);
  r.read("drop_open_s", p.drop_open_s, 0.0, 1.0);
  r.read("drop_max_s", p.drop_max_s, 0.001, 5.0);
  r.read("lift_clearance_mm", p.lift_clearance_mm, 0.0, 100.0);
  r.read("approach_clearance_mm", p.approach_clearance_mm, 0.0, 20.0);
  r.read("needle_offset_y_mm", p.needle_offset_y_mm, 0.0, 30.0);
  r.read("needle_length_mm", p.needle_length_mm, 5.0, 500.0);
  return p;
}

}  // namespace rowfeed::plant::dem
