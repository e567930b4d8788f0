// The hysteretic (Walton-Braun) normal contact law, ContactLaw::hysteretic (issue #17 item 3).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <numbers>
#include <tuple>
#include <vector>

#include "plant/dem/engine.hpp"
#include "plant/dem/params.hpp"
#include "plant/dem/pick.hpp"

#include <nlohmann/json.hpp>

using namespace rowfeed::plant::dem;

namespace {
// No gravity, no cohesion, no dashpot: the spring alone.
DemParams plastic_params(EngineKind engine) {
  DemParams p;
  p.engine = engine;
  p.gravity_m_s2 = 0.0;
  p.particle_particle.cohesion_j_m3 = 0.0;
  p.particle_cell.cohesion_j_m3 = 0.0;
  p.contact_law = ContactLaw::hysteretic;
  p.hysteretic.k1_factor = 0.5;
  p.hysteretic.damping_ratio = 0.0;
  return p;
}

// The normal force on particle 1 of two equal spheres (r) held at overlap ov, quasi-statically
// (the positions are set, the step is too short to move them).
struct Pair {
  explicit Pair(const DemParams& p, double r) : e(p, 1e-13), r(r) {
    e.set_particles({0.0, 2 * r}, {0.0, 0.0}, {0.01, 0.01}, {r, r});
  }
  double force_at(double ov) {
    e.x[0] = 0.0;
    e.x[1] = 2 * r - ov;
    e.vx[0] = e.vx[1] = 0.0;
    e.step();
    return e.fx[1];
  }
  Engine e;
  double r;
};
}  // namespace

TEST_CASE("hysteretic law: k1 on loading, k2 on unloading, permanent overlap delta_max (1 - k1/k2)") {
  const auto [engine, tol] = GENERATE(std::make_tuple(EngineKind::reference, 1e-9),
                                      std::make_tuple(EngineKind::fast, 2e-5));
  CAPTURE(engine_name(engine));
  const DemParams p = plastic_params(engine);
  const double r = 1e-3;
  const PairLaw law = PairLaw::make(p.particle, p.particle, p.particle_particle, p.hysteretic);
  const double k1 = p.hysteretic.k1_factor * law.e_star_pa * (0.5 * r);  // R* = r / 2
  const double k2 = k1 / (p.particle_particle.restitution * p.particle_particle.restitution);
  CHECK(law.k2_ratio == Approx(25.0).epsilon(1e-12));  // e = 0.2 (Table 6) -> k2 = k1 / e^2
  const double dmax = 2e-5, dp = dmax * (1 - k1 / k2);
  Pair pr(p, r);
  // Loading: F = k1 delta all the way to delta_max.
  for (int s = 1; s <= 20; ++s) {
    const double ov = dmax * s / 20.0;
    CHECK(pr.force_at(ov) == Approx(k1 * ov).epsilon(tol));
  }
  CHECK(pr.e.pair_max_overlap_m(0, 1) == Approx(dmax).epsilon(tol));
  // Unloading: F = k2 (delta - delta_p), zero below delta_p (the spring never pulls).
  for (int s = 19; s >= 0; --s) {
    const double ov = dp + (dmax - dp) * s / 20.0;
    CHECK(pr.force_at(ov) == Approx(k2 * (ov - dp)).epsilon(tol).margin(tol * k1 * dmax));
  }
  CHECK(pr.force_at(dp * (1 + 1e-4)) > 0.0);
  // (the tangential spring may leave a rounding residue along x, far below 1e-15 N)
  CHECK(std::fabs(pr.force_at(dp * (1 - 1e-4))) < 1e-15);
  CHECK(std::fabs(pr.force_at(0.5 * dp)) < 1e-15);
  // Reloading retraces k2 up to the old maximum, then loads along k1 again.
  CHECK(pr.force_at(0.5 * (dp + dmax)) == Approx(k2 * 0.5 * (dmax - dp)).epsilon(tol));
  CHECK(pr.force_at(1.5 * dmax) == Approx(k1 * 1.5 * dmax).epsilon(tol));
  CHECK(pr.e.pair_max_overlap_m(0, 1) == Approx(1.5 * dmax).epsilon(tol));
  // Apart: the history goes with the contact.
  pr.force_at(-1e-6);
  CHECK(pr.e.pair_max_overlap_m(0, 1) == 0.0);
  CHECK(pr.force_at(0.5 * dmax) == Approx(k1 * 0.5 * dmax).epsilon(tol));
}

TEST_CASE("hysteretic law at a wall: the same loop with the pair's E* and R* = r") {
  const DemParams p = plastic_params(EngineKind::reference);
  const double r = 1e-3;
  Engine e(p, 1e-13);
  e.set_particles({0.0}, {0.0}, {r}, {r});
  e.add_plane(Plane{{0, 0, 1}, 0.0, {}, true});
  const PairLaw law = PairLaw::make(p.particle, p.cell, p.particle_cell, p.hysteretic);
  const double k1 = p.hysteretic.k1_factor * law.e_star_pa * r;
  const double k2 = k1 / (p.particle_cell.restitution * p.particle_cell.restitution);  // e 0.4
  auto force_at = [&](double ov) {
    e.z[0] = r - ov;
    e.vz[0] = 0.0;
    e.step();
    return e.fz[0];
  };
  const double dmax = 3e-5, dp = dmax * (1 - k1 / k2);
  CHECK(force_at(0.5 * dmax) == Approx(k1 * 0.5 * dmax).epsilon(1e-9));
  CHECK(force_at(dmax) == Approx(k1 * dmax).epsilon(1e-9));
  CHECK(force_at(0.5 * (dp + dmax)) == Approx(k2 * 0.5 * (dmax - dp)).epsilon(1e-9));
  CHECK(force_at(dp * (1 + 1e-4)) > 0.0);
  CHECK(std::fabs(force_at(dp * (1 - 1e-4))) < 1e-15);
}

TEST_CASE("hysteretic law: a cycle dissipates the loop's area, an impact rebounds at sqrt(k1/k2)") {
  const auto [engine, tol] = GENERATE(std::make_tuple(EngineKind::reference, 0.01),
                                      std::make_tuple(EngineKind::fast, 0.01));
  CAPTURE(engine_name(engine));
  const DemParams p = plastic_params(engine);
  const double r = 1e-3;
  const PairLaw law = PairLaw::make(p.particle, p.particle, p.particle_particle, p.hysteretic);
  const double k1 = p.hysteretic.k1_factor * law.e_star_pa * (0.5 * r), k2 = law.k2_ratio * k1;
  // Quasi-static: the work of the force around load-unload equals the loop's area,
  // 1/2 k1 dmax^2 - 1/2 k2 (dmax - dp)^2 = 1/2 k1 dmax^2 (1 - k1/k2).
  {
    Pair pr(p, r);
    const double dmax = 2e-5;
    const int n = 2000;
    double work = 0.0, f_prev = pr.force_at(0.0), ov_prev = 0.0;
    for (int s = 1; s <= 2 * n; ++s) {
      const double ov = s <= n ? dmax * s / n : dmax * (2 * n - s) / n;
      const double f = pr.force_at(ov);
      work += 0.5 * (f + f_prev) * (ov - ov_prev);
      f_prev = f;
      ov_prev = ov;
    }
    CHECK(work == Approx(0.5 * k1 * dmax * dmax * (1 - k1 / k2)).epsilon(tol));
  }
  // Dynamic: a head-on impact loses the same area for the overlap it reached, and the
  // rebound is e = sqrt(k1/k2) = 0.2, Table 6's restitution.
  {
    DemParams q = p;
    q.dt_s = 0.0;  // the law's own step
    Engine e(q);
    e.set_particles({-1.02 * r, 1.02 * r}, {0, 0}, {0.05, 0.05}, {r, r});
    const double v0 = 0.1;
    e.vx[0] = v0;
    e.vx[1] = -v0;
    const double m = e.m[0], ke0 = 2 * 0.5 * m * v0 * v0;
    double ov_max = 0.0;
    for (int k = 0; k < 200000 && !(e.x[1] - e.x[0] > 2.04 * r && e.vx[1] > 0); ++k) {
      e.step();
      ov_max = std::max(ov_max, 2 * r - (e.x[1] - e.x[0]));
    }
    const double ke1 = 0.5 * m * (e.vx[0] * e.vx[0] + e.vx[1] * e.vx[1]);
    CHECK(ke0 - ke1 == Approx(0.5 * k1 * ov_max * ov_max * (1 - k1 / k2)).epsilon(0.03));
    CHECK((e.vx[1] - e.vx[0]) / (2 * v0) == Approx(std::sqrt(k1 / k2)).epsilon(0.03));
  }
}

TEST_CASE("hysteretic law: the step resolves the stiff branch, hertz keeps the Rayleigh step") {
  DemParams p;
  const double r = 1.06e-3;
  const double rayleigh = p.dt_fraction_of_rayleigh * rayleigh_time_s(r, p.particle);
  CHECK(time_step_s(p, r) == rayleigh);
  p.contact_law = ContactLaw::hysteretic;
  const double dt = time_step_s(p, r);
  // Each of the three pair types: at most dt_fraction_of_contact pi sqrt(m*/k2).
  const double m = p.particle.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  for (const auto& [law, f] :
       {std::pair{PairLaw::make(p.particle, p.particle, p.particle_particle, p.hysteretic), 0.5},
        std::pair{PairLaw::make(p.particle, p.cell, p.particle_cell, p.hysteretic), 1.0},
        std::pair{PairLaw::make(p.particle, p.needle, p.particle_needle, p.hysteretic), 1.0}}) {
    const double k2 = law.k2_ratio * law.k1_pre * f * r;
    CHECK(dt <= p.hysteretic.dt_fraction_of_contact * std::numbers::pi * std::sqrt(f * m / k2) * (1 + 1e-12));
  }
  CHECK(dt <= rayleigh);
  p.dt_s = 3e-6;
  CHECK(time_step_s(p, r) == 3e-6);
}

TEST_CASE("DEM params: contact_law and its constants, bad values named") {
  const DemParams p = dem_params_from_json(
      {{"contact_law", "hysteretic"}, {"hysteretic", {{"k1_factor", 2.0}, {"k2_over_k1", 8.0}}}});
  CHECK(p.contact_law == ContactLaw::hysteretic);
  CHECK(p.hysteretic.k1_factor == 2.0);
  CHECK(p.hysteretic.k2_over_k1 == 8.0);
  CHECK(dem_params_from_json(nlohmann::json::object()).contact_law == ContactLaw::hertz);
  CHECK_THROWS_WITH(dem_params_from_json({{"contact_law", "eepa"}}, "p.json"),
                    Catch::Contains("p.json: contact_law") && Catch::Contains("hysteretic"));
  CHECK_THROWS_WITH(dem_params_from_json({{"hysteretic", {{"k2_over_k1", 0.5}}}}, "p.json"),
                    Catch::Contains("p.json: hysteretic.k2_over_k1") && Catch::Contains(">= 1"));
  CHECK_THROWS_WITH(dem_params_from_json({{"hysteretic", {{"k1_factor", -1.0}}}}, "p.json"),
                    Catch::Contains("p.json: hysteretic.k1_factor"));
  CHECK_THROWS_WITH(dem_params_from_json({{"hysteretic", {{"k1", 1.0}}}}, "p.json"),
                    Catch::Contains("hysteretic.k1") && Catch::Contains("unknown"));
}

TEST_CASE("config/dem_plastic.json: the compression test at 4 mm within 25 % of TIAN et al. 2023's F(4)") {
  // F(x) = 0.0650x^3 - 0.6742x^2 + 3.6020x - 0.7548 N (TIAN et al. 2023): F(4) = 7.03 N. The
  // hertz default gives 1.02 N at 4 mm (seeds 1-4, docs/dem.md). The calibrated law, seeds 1-4
  // as `rowfeed dem --compress 8 --seed S --params config/dem_plastic.json`: 5.67 / 5.35 / 6.01 /
  // 4.74 N, mean 5.44 N (-23 %). One seed alone is not enough (seed 4 is -33 %): the mean of the
  // four is what the calibration claims, so that is what is checked.
  std::ifstream in(std::string(ROWFEED_SOURCE_DIR) + "/config/dem_plastic.json");
  REQUIRE(in);
  const DemParams params = dem_params_from_json(nlohmann::json::parse(in), "config/dem_plastic.json");
  REQUIRE(params.contact_law == ContactLaw::hysteretic);
  static PackingCache cache(default_packing_cache_dir());
  const double f4 = 0.0650 * 64 - 0.6742 * 16 + 3.6020 * 4 - 0.7548;
  double sum = 0.0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    PlugSetup s;
    s.params = params;
    s.packing = cache.get(params, CellGeometry::for_tray(72), seed);
    s.seedling.seed = seed;
    const auto curve = compression_test(s, 4.0);
    REQUIRE(curve.size() == 5);
    REQUIRE(curve.back().first == Approx(4.0));
    sum += curve.back().second;
    if (seed == 1) {
      // The hertz default on the same packing stays far below it (the soft plug of before).
      PlugSetup h = s;
      h.params.contact_law = ContactLaw::hertz;
      h.params.bond_modulus_pa = DemParams{}.bond_modulus_pa;
      h.params.wall_pull_off_n = DemParams{}.wall_pull_off_n;
      CHECK(compression_test(h, 4.0).back().second < 0.6 * f4);
    }
  }
  CHECK(sum / 4 == Approx(f4).epsilon(0.25));
}
