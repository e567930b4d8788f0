#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <numbers>

#include "plant/dem/dem_plug_model.hpp"
#include "plant/dem/engine.hpp"
#include "plant/dem/pick.hpp"
#include "plant/dem/params.hpp"

#include <nlohmann/json.hpp>

using namespace rowfeed::plant::dem;
namespace plant = rowfeed::plant;

namespace {
DemParams no_gravity() {
  DemParams p;
  p.gravity_m_s2 = 0.0;
  return p;
}

// Small, coarse plugs keep the suite fast; physics is the same at any resolution.
DemParams small_plug() {
  DemParams p;
  p.target_particles = 260;
  return p;
}

std::shared_ptr<const Packing> small_packing() {
  static PackingCache cache;  // test-local; the library keeps no global state
  return cache.get(small_plug(), CellGeometry::for_tray(72), 7);
}

// The small plug bonded throughout with bonds that do not break: it comes out whole.
PlugSetup strongly_rooted() {
  PlugSetup s;
  s.params = small_plug();
  s.params.bond_probability = 1.0;
  s.params.bond_tensile_pa = 1e7;
  s.params.bond_shear_pa = 1e7;
  s.packing = small_packing();
  s.seedling.root_binding = 1.0;
  return s;
}

plant::PickConditions short_pick(double lift_mm = 50.0) {
  plant::PickConditions c = hu2022_conditions(72, 34.0, 4.0);
  c.path = hu2022_path(34.0, 4.0, 280.0, 11.0, lift_mm);
  return c;
}
}  // namespace

TEST_CASE("Rayleigh time of the smallest peer particle (r = 0.5 mm) is 3.82e-5 s") {
  // pi r sqrt(rho/G) / (0.1631 nu + 0.8766) with HU et al. 2022 Table 6: 3.82e-5 s (peers' README).
  CHECK(rayleigh_time_s(0.5e-3, Material{}) == Approx(3.82e-5).epsilon(0.002));
  CHECK(DemParams{}.particle.youngs_pa() == Approx(3.98e6).epsilon(0.001));
}

TEST_CASE("two-particle Hertz normal force and SJKR pull match the closed forms") {
  // The reference engine to 1e-6; the fast one (float kernels) to 1e-5, also at a small
  // overlap of 1e-7 m, where forming ri + rj - d in float would lose it (2e-10 m per ulp of d)
  // and the gather's (ri + rj)^2 - d^2 does not.
  const auto [engine, tol, ov] = GENERATE(std::make_tuple(EngineKind::reference, 1e-6, 2e-5),
                                          std::make_tuple(EngineKind::fast, 1e-5, 2e-5),
                                          std::make_tuple(EngineKind::fast, 1e-5, 1e-7));
  CAPTURE(engine_name(engine), ov);
  DemParams p = no_gravity();
  p.engine = engine;
  p.particle_particle.cohesion_j_m3 = 0.0;
  p.dt_s = 1e-12;  // positions do not move: the force is the static one
  const double r = 1e-3;
  Engine e(p);
  e.set_particles({0.0, 2 * r - ov}, {0.0, 0.0}, {0.01, 0.01}, {r, r});
  e.step();
  // E* = E / (2 (1 - nu^2)), R* = r / 2: F = 4/3 E* sqrt(R* ov) ov
  const double es = p.particle.youngs_pa() / (2 * (1 - p.particle.poisson * p.particle.poisson));
  const double f = 4.0 / 3.0 * es * std::sqrt(0.5 * r * ov) * ov;
  CHECK(-e.fx[0] == Approx(f).epsilon(tol));
  CHECK(e.fx[1] == Approx(f).epsilon(tol));

  DemParams pc = p;
  pc.particle_particle.cohesion_j_m3 = 2e4;
  Engine c(pc);
  c.set_particles({0.0, 2 * r - ov}, {0.0, 0.0}, {0.01, 0.01}, {r, r});
  c.step();
  // Lens circle of equal spheres at distance d: a^2 = r^2 - d^2/4.
  const double d = 2 * r - ov;
  const double area = std::numbers::pi * (r * r - d * d / 4);
  CHECK(-c.fx[0] == Approx(f - 2e4 * area).epsilon(tol));
}

TEST_CASE("normal impact restitution is the set value within 5 %") {
  for (double e_set : {0.2, 0.6}) {
    DemParams p = no_gravity();
    p.particle_particle.cohesion_j_m3 = 0.0;
    p.particle_particle.restitution = e_set;
    p.dt_fraction_of_rayleigh = 0.05;
    Engine e(p);
    const double r = 1e-3;
    e.set_particles({-1.05 * r, 1.05 * r}, {0, 0}, {0.05, 0.05}, {r, r});
    e.vx[0] = 0.1;
    e.vx[1] = -0.1;
    for (int k = 0; k < 200000 && !(e.x[1] - e.x[0] > 2.05 * r && e.vx[1] > 0); ++k) e.step();
    const double e_out = (e.vx[1] - e.vx[0]) / 0.2;
    CHECK(e_out == Approx(e_set).epsilon(0.05));
  }
}

TEST_CASE("scaled inertia: weight on the floor stays rho g V, the step grows with its root") {
  for (double k : {1.0, 9.0}) {
    DemParams p;
    p.particle_particle.cohesion_j_m3 = 0.0;
    p.particle_cell.cohesion_j_m3 = 0.0;
    p.inertia_scale = k;
    Engine e(p);
    e.set_cell(CellGeometry::for_tray(72));
    const double r = 1.5e-3;
    e.set_particles({0.0}, {0.0}, {r * 1.01}, {r});
    for (int s = 0; s < 40000; ++s) e.step();  // rests on the floor (restitution 0.4)
    const double weight = 793.85 * 4.0 / 3.0 * std::numbers::pi * r * r * r * 9.81;
    CHECK(-e.plane_force_n(0).z == Approx(weight).epsilon(0.01));
    CHECK(e.mass_kg(0) * 9.81 == Approx(weight).epsilon(1e-12));
    CHECK(e.dt_s() == Approx(0.2 * rayleigh_time_s(r, p.particle) * std::sqrt(k)).epsilon(1e-12));
  }
}

TEST_CASE("keeping particles keeps the bonds between them, renumbered") {
  DemParams p = no_gravity();
  Engine e(p);
  const double r = 1e-3;
  e.set_particles({0.0, 2 * r, 4 * r}, {0, 0, 0}, {0.01, 0.01, 0.01}, {r, r, r});
  e.add_bond(0, 1, 1e5, 1e5, 3);
  e.add_bond(1, 2, 1e5, 1e5, 4);
  e.keep_particles({0, 1, 1});
  REQUIRE(e.size() == 2);
  REQUIRE(e.bonds_total() == 1);
  CHECK(e.bond_i()[0] == 0);
  CHECK(e.bond_j()[0] == 1);
  CHECK(e.x[0] == Approx(2 * r));
}

TEST_CASE("a cloud of colliding and bonded particles keeps its momentum to rounding") {
  // No gravity and no walls: every contact and bond force acts equal and opposite on its two
  // particles, so the total momentum stays zero. The force passes gather touching pairs and
  // bonds into batches of 64 and add the results back; a result added to the wrong particle
  // or dropped at a batch boundary would show here.
  DemParams p = no_gravity();
  p.bond_tensile_pa = 2e3;  // weak: some break under the random motion
  p.bond_shear_pa = 2e3;
  Engine e(p);
  const double r = 1e-3, a = 1.98 * r;  // lattice spacing: most neighbours overlap a little
  SplitMix64 rng{42};
  std::vector<double> x, y, z, rr;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j)
      for (int k = 0; k < 7; ++k) {
        x.push_back(i * a + 0.02 * r * rng.uniform());
        y.push_back(j * a + 0.02 * r * rng.uniform());
        z.push_back(k * a + 0.02 * r * rng.uniform());
        rr.push_back(r * (0.95 + 0.1 * rng.uniform()));
      }
  e.set_particles(x, y, z, rr);
  const std::size_t n = e.size();
  double mean[3] = {0, 0, 0}, mass = 0;
  for (std::size_t i = 0; i < n; ++i) {
    e.vx[i] = 0.05 * (rng.uniform() - 0.5);
    e.vy[i] = 0.05 * (rng.uniform() - 0.5);
    e.vz[i] = 0.05 * (rng.uniform() - 0.5);
    e.wx[i] = 20 * (rng.uniform() - 0.5);
    mean[0] += e.m[i] * e.vx[i]; mean[1] += e.m[i] * e.vy[i]; mean[2] += e.m[i] * e.vz[i];
    mass += e.m[i];
  }
  for (std::size_t i = 0; i < n; ++i) {
    e.vx[i] -= mean[0] / mass; e.vy[i] -= mean[1] / mass; e.vz[i] -= mean[2] / mass;
  }
  // Bond the lattice neighbours (along x and y only, so contacts alone hold the z layers).
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j)
      for (int k = 0; k < 7; ++k) {
        const int id = (i * 7 + j) * 7 + k;
        if (i + 1 < 7) e.add_bond(id, id + 49, p.bond_tensile_pa, p.bond_shear_pa, 0);
        if (j + 1 < 7) e.add_bond(id, id + 7, p.bond_tensile_pa, p.bond_shear_pa, 0);
      }
  REQUIRE(e.bonds_total() == 2 * 6 * 7 * 7);
  double scale = 0;
  for (std::size_t i = 0; i < n; ++i)
    scale += e.m[i] * (std::fabs(e.vx[i]) + std::fabs(e.vy[i]) + std::fabs(e.vz[i]));
  e.step();
  CHECK(e.contact_count() > 3 * 64);  // several batches of pairs at the start
  for (int s = 1; s < 3000; ++s) e.step();
  CHECK(e.bonds_broken() > 0);
  CHECK(e.bonds_broken() < e.bonds_total());
  double pm[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    pm[0] += e.m[i] * e.vx[i]; pm[1] += e.m[i] * e.vy[i]; pm[2] += e.m[i] * e.vz[i];
  }
  // Rounding of 3000 steps of ~1e3 force terms each stays far below 1e-9 of the momentum scale.
  for (double c : pm) CHECK(std::fabs(c) < 1e-9 * scale);
}

TEST_CASE("a particle flung metres away does not blow up the neighbour grid") {
  // Bins of one cut-off (~4.7 mm here) over a 10 m cube would be 256^3 ints (67 MB) a build;
  // the grid is capped at 8 bins a particle, and the pair in touch is still found.
  DemParams p = no_gravity();
  Engine e(p);
  const double r = 1e-3;
  e.set_particles({0.0, 1.9 * r, 10.0}, {0.0, 0.0, 10.0}, {0.0, 0.0, 10.0}, {r, r, r});
  e.step();
  CHECK(e.contact_count() == 1);
  CHECK(e.bytes_allocated() < 100000);
}

TEST_CASE("a needle moving into a free particle throws it off at (1 + e) times its speed") {
  // A kinematic wall reverses the approach speed times the restitution: the particle leaves
  // at v (1 + e). The needle starts 8 mm away, so the particle joins the needle's candidate
  // list only after several refreshes of it (the list holds while the needle moves less than
  // half a skin).
  for (double e_set : {0.3, 0.6}) {
    DemParams p = no_gravity();
    p.particle_needle.restitution = e_set;
    p.particle_needle.cohesion_j_m3 = 0.0;
    p.dt_fraction_of_rayleigh = 0.05;
    Engine e(p);
    const double r = 1e-3, v = 0.1;
    e.set_particles({0.0}, {0.0}, {0.0}, {r});
    Capsule c;
    c.radius_m = 1e-3;
    c.a = {-10e-3, 0.0, -5e-3};
    c.b = {-10e-3, 0.0, 5e-3};
    c.vel_m_s = {v, 0.0, 0.0};
    const int k = e.add_capsule(c);
    bool touched = false;
    for (int s = 0; s < 400000 && !(touched && e.capsule_force_n(k).x == 0.0); ++s) {
      // The engine moves no wall: the caller does, at the velocity it declares.
      Capsule& cp = e.capsule(k);
      cp.a.x += v * e.dt_s();
      cp.b.x += v * e.dt_s();
      e.step();
      touched = touched || e.capsule_force_n(k).x != 0.0;
    }
    REQUIRE(touched);
    CHECK(e.vx[0] == Approx(v * (1 + e_set)).epsilon(0.05));
    CHECK(e.vy[0] == Approx(0.0).margin(1e-9));
  }
}

TEST_CASE("spin inertia x3: the grip at 0.2 T_R is that of a twice finer step, physical spin is not") {
  // The spins the tangential springs drive are the plug's fastest modes (omega^2 3.2x the
  // normal modes'); under-resolved at 0.2 T_R they heat the packing, which then holds the
  // needles with less force. Summed over three bond draws of the small plug, so that no
  // single draw's scatter decides the comparison. Session 13: most of the loss came from the
  // needles' start inside particles (approach_clearance_mm = 0, the parent's start): grip
  // 26.8 against 85.0 N at the finer step; with the approach (the default) physical spin at
  // 0.2 T_R holds 60.2 against 72.2 N, and x3 87.0 (88.2 at the finer step).
  double approach_mm = DemParams{}.approach_clearance_mm;
  auto grip = [&approach_mm](double spin_scale, double dt_fraction) {
    PlugSetup s;
    s.params = small_plug();
    s.params.approach_clearance_mm = approach_mm;
    s.params.rotational_inertia_scale = spin_scale;
    s.params.dt_fraction_of_rayleigh = dt_fraction;
    s.params.drop_open_s = 0.0;
    s.params.lift_clearance_mm = 0.0;
    s.packing = small_packing();
    double sum = 0.0;
    for (std::uint64_t seed : {1, 2, 3}) {
      s.seedling.seed = seed;
      sum += run_pick(s, short_pick(2.0)).grip_force_n;
    }
    return sum;
  };
  const double fine = grip(1.0, 0.1);
  const double dflt = grip(DemParams{}.rotational_inertia_scale, DemParams{}.dt_fraction_of_rayleigh);
  CHECK(dflt > 0.75 * fine);
  CHECK(dflt < 1.3 * fine);
  CHECK(grip(1.0, 0.2) < 0.9 * dflt);  // physical spin at 0.2 T_R: 0.69 x3's
  approach_mm = 0.0;  // the needles start inside the particles standing above the top
  CHECK(grip(1.0, 0.2) < 0.6 * grip(1.0, 0.1));
}

TEST_CASE("a settled packing: solid fraction in the random-packing band, same seed same bits") {
  const Packing a = fill_cell(small_plug(), CellGeometry::for_tray(72), 7);
  // Peer LIGGGHTS packing of the same cell: 0.531. Coarse cohesive frictional spheres with
  // walls of a few diameters: between loose random (~0.50 with walls) and dense random 0.64.
  CHECK(a.solid_fraction > 0.45);
  CHECK(a.solid_fraction < 0.64);
  CHECK(a.top_mm > 0.8 * 44.0);
  CHECK(a.top_mm < 44.0 + 1e-9);
  CHECK(a.contacts_per_particle > 2.5);
  const auto b = small_packing();  // same params, cell and seed via the cache
  REQUIRE(b->size() == a.size());
  for (std::size_t i = 0; i < a.size(); ++i) REQUIRE(b->x_mm[i] == a.x_mm[i]);
}

TEST_CASE("a short pick is deterministic: twice, and on 1 vs 2 threads") {
  const EngineKind engine = GENERATE(EngineKind::reference, EngineKind::fast);
  CAPTURE(engine_name(engine));
  DemModelOptions o;
  o.params = small_plug();
  o.params.engine = engine;
  o.packing_variants = 1;
  std::vector<plant::PickConditions> cs(2, short_pick(20.0));
  std::vector<plant::Seedling> ss(2);
  ss[0].seed = 11;
  ss[1].seed = 12;
  ss[1].root_binding = 0.5;
  o.threads = 1;
  DemPlugModel one(o);
  o.threads = 2;
  DemPlugModel two(o);
  const auto r1 = one.pick_row(cs, ss);
  const auto r2 = two.pick_row(cs, ss);
  const auto r3 = one.pick_row(cs, ss);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(r1[k].pull_out_force_n == r2[k].pull_out_force_n);
    CHECK(r1[k].mass_lost_fraction == r2[k].mass_lost_fraction);
    CHECK(r1[k].root_damage == r2[k].root_damage);
    CHECK(r1[k].pull_out_force_n == r3[k].pull_out_force_n);
    CHECK(r1[k].lifted == r3[k].lifted);
    CHECK(r1[k].release_delay_s == r2[k].release_delay_s);
    CHECK(r1[k].release_speed_mm_s == r2[k].release_speed_mm_s);
  }
  CHECK(r1[0].pull_out_force_n != r1[1].pull_out_force_n);  // different seedlings differ
}

TEST_CASE("needles in a loose packing lift nothing, with strong root bonds the plug comes out") {
  PlugSetup loose;
  loose.params = small_plug();
  loose.params.particle_particle.cohesion_j_m3 = 0.0;
  loose.packing = small_packing();
  loose.seedling.root_binding = 0.0;  // no bonds
  const PickResult a = run_pick(loose, short_pick());
  CHECK_FALSE(a.lifted);
  CHECK(a.mass_lost_fraction > 0.7);
  CHECK(a.root_bonds_total == 0);

  PlugSetup bonded = loose;
  bonded.params.bond_probability = 1.0;
  bonded.params.bond_tensile_pa = 1e7;
  bonded.params.bond_shear_pa = 1e7;
  bonded.seedling.root_binding = 1.0;
  const PickResult b = run_pick(bonded, short_pick());
  CHECK(b.root_bonds_total > static_cast<int>(b.particles));
  CHECK(b.lifted);
  CHECK(b.mass_lost_fraction < 0.15);
  // Lifting the whole plug takes at least its weight (rho * phi * V g).
  const Packing& pk = *loose.packing;
  double m = 0;
  for (double r : pk.r_mm) m += 793.85 * 4.0 / 3.0 * std::numbers::pi * std::pow(r * 1e-3, 3);
  CHECK(b.pull_out_force_n > 0.9 * m * 9.81);
}

TEST_CASE("drop phase: withdrawn needles release a whole plug, needles that glue it keep it") {
  const PlugSetup bonded = strongly_rooted();
  const PickResult a = run_pick(bonded, short_pick(30.0));
  REQUIRE(a.lifted);
  // The 30 mm lift leaves the plug's bottom in the cell: it is lifted on until clear of the
  // rim (44 + 3 mm), then brought to rest; the plug rises with the needles, once (a lift
  // counted twice would give 2x). Out of the cell the squeezed plug rides a few mm up the
  // needles, which lean outward going up, so the plug may rise somewhat more than the lift.
  CHECK(a.lift_mm > 47.0);
  CHECK(a.lift_mm < 52.0);
  CHECK(a.plug_rise_mm > 0.85 * a.lift_mm);
  CHECK(a.plug_rise_mm < 1.2 * a.lift_mm);
  REQUIRE(a.drop_simulated);
  CHECK(a.released);
  // It leaves while the needles withdraw (0.1 s), falling at most from rest since then.
  CHECK(a.release_delay_s > 0.0);
  CHECK(a.release_delay_s < bonded.params.drop_max_s);
  CHECK(a.release_speed_mm_s > -50.0);
  CHECK(a.release_speed_mm_s < 9810.0 * a.release_delay_s + 50.0);

  PlugSetup glued = bonded;
  glued.params.particle_needle.cohesion_j_m3 = 5e6;  // far above the plug's weight per area
  const PickResult b = run_pick(glued, short_pick(30.0));
  REQUIRE(b.lifted);
  CHECK(b.drop_simulated);
  CHECK_FALSE(b.released);

  PlugSetup none = bonded;
  none.params.drop_open_s = 0.0;
  CHECK_FALSE(run_pick(none, short_pick(30.0)).drop_simulated);
}

TEST_CASE("VTK frames (--vtk): one every 10 ms of pick and drop, legacy VTK ParaView reads") {
  PlugSetup s = strongly_rooted();
  const auto dir = std::filesystem::temp_directory_path() / "rowfeed_test_vtk";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  s.vtk_dir = dir.string();
  const PickResult r = run_pick(s, short_pick(20.0));
  REQUIRE(r.drop_simulated);
  int plugs = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir))
    plugs += f.path().filename().string().rfind("plug_", 0) == 0 ? 1 : 0;
  // Frames at 0, 10, 20 ms ... of the whole simulated time, pick and drop.
  CHECK(plugs == static_cast<int>(std::floor(r.sim_time_s / 0.01 + 1e-9)) + 1);
  std::ifstream first(dir / "plug_00000.vtk");
  std::string line;
  std::getline(first, line);
  CHECK(line == "# vtk DataFile Version 3.0");
  std::ifstream last(dir / ("plug_" + std::string(5 - std::to_string(plugs - 1).size(), '0') +
                            std::to_string(plugs - 1) + ".vtk"));
  int points = -1;
  while (std::getline(last, line))
    if (line.rfind("POINTS ", 0) == 0) points = std::stoi(line.substr(7));
  // The drop keeps only the carried plug.
  CHECK(points > r.particles / 2);
  CHECK(points <= r.particles);
  std::filesystem::remove_all(dir);
}

TEST_CASE("surrogate table: exact at nodes, linear between, clamped outside") {
  SurrogateTable t;
  t.axes = {std::vector<double>{30, 38}, {2, 6}, {280}, {40}, {1.0}};
  // value = depth + 10 * clamp in every output column (multilinear reproduces it exactly)
  for (double d : t.axes[0])
    for (double c : t.axes[1]) t.values.push_back({d + 10 * c, 0, 0, 0, 0});
  CHECK(t.eval({30, 2, 280, 40, 1})[0] == Approx(50));
  CHECK(t.eval({34, 5, 999, 0, 7})[0] == Approx(84));
  CHECK(t.eval({50, 6, 280, 40, 1})[0] == Approx(98));
  const auto back = SurrogateTable::from_json(t.to_json());
  CHECK(back.eval({34, 5, 280, 40, 1})[0] == Approx(84));
}

TEST_CASE("DEM params from JSON name the bad key") {
  nlohmann::json j = {{"bond_tensile_pa", 5e4}, {"particle", {{"poisson", 0.3}}}};
  const DemParams p = dem_params_from_json(j);
  CHECK(p.bond_tensile_pa == 5e4);
  CHECK(p.particle.poisson == 0.3);
  CHECK_THROWS_WITH(dem_params_from_json({{"bond_tensil_pa", 1.0}}),
                    Catch::Contains("bond_tensil_pa") && Catch::Contains("unknown"));
  CHECK_THROWS_WITH(dem_params_from_json({{"particle", {{"poisson", "x"}}}}),
                    Catch::Contains("particle.poisson") && Catch::Contains("number"));
  CHECK_THROWS_WITH(dem_params_from_json({{"particle", {{"poison", 0.3}}}}, "dem.json"),
                    Catch::Contains("dem.json: particle.poison: unknown key 'poison' (did you mean 'poisson'?)"));
  CHECK(dem_params_from_json({{"_source", "HU 2022"}, {"particle", {{"_note", 1}, {"poisson", 0.3}}}}).particle.poisson ==
        0.3);
}

TEST_CASE("config/dem_fast.json: a coarse plug whose roots' wall pull-off keeps the default's per area") {
  std::ifstream in(std::string(ROWFEED_SOURCE_DIR) + "/config/dem_fast.json");
  REQUIRE(in);
  const DemParams fast = dem_params_from_json(nlohmann::json::parse(in));
  const DemParams dflt;
  const CellGeometry cell = CellGeometry::for_tray(72);
  // Fewer particles touch the wall as they grow (~1/r^2), so the pull-off per contact scales
  // with r^2 (docs/dem.md, Speed): 0.1 N x (1.528 / 1.059)^2 = 0.208 N.
  const double area_ratio = std::pow(fast.r_min_mm(cell) / dflt.r_min_mm(cell), 2);
  CHECK(fast.wall_pull_off_n == Approx(dflt.wall_pull_off_n * area_ratio).epsilon(0.01));
  CHECK(fast.target_particles < dflt.target_particles / 2);
  // Same step rule: the coarse plug's step grows with its smallest radius.
  CHECK(fast.dt_fraction_of_rayleigh == dflt.dt_fraction_of_rayleigh);
  CHECK(fast.rotational_inertia_scale == dflt.rotational_inertia_scale);
}

TEST_CASE("fast engine: the same plug, bonds and outcome scale as the reference, not the same bits") {
  // The fast engine reorders the particles along a Morton curve and bonds the same pairs (the
  // draw is in the packing's order); its float kernels round differently, so a pick is another
  // realisation of the same physics: equal counts, outputs near, bits not equal.
  PlugSetup s;
  s.params = small_plug();
  s.params.drop_open_s = 0.0;
  s.packing = small_packing();
  s.seedling.seed = 3;
  const auto c = short_pick(20.0);
  const PickResult ref = run_pick(s, c);
  s.params.engine = EngineKind::fast;
  const PickResult fast = run_pick(s, c);
  CHECK(fast.particles == ref.particles);
  CHECK(fast.root_bonds_total == ref.root_bonds_total);
  CHECK(fast.steps == ref.steps);
  CHECK(fast.lifted == ref.lifted);
  CHECK(fast.pull_out_force_n != ref.pull_out_force_n);
  // About two seed-to-seed standard deviations of the default plug (pull-out +-16 %, mass lost
  // +-0.027 over 6 seeds, docs/dem.md); measured here: 1.91 against 1.68 N, 0.143 against 0.163.
  CHECK(fast.pull_out_force_n == Approx(ref.pull_out_force_n).epsilon(0.3));
  CHECK(fast.mass_lost_fraction == Approx(ref.mass_lost_fraction).margin(0.08));
}

TEST_CASE("DEM params: engine is reference or fast, anything else named") {
  CHECK(dem_params_from_json({{"engine", "fast"}}).engine == EngineKind::fast);
  CHECK(dem_params_from_json({{"engine", "reference"}}).engine == EngineKind::reference);
  CHECK_THROWS_WITH(dem_params_from_json({{"engine", "quick"}}, "p.json"), Catch::Contains("p.json: engine"));
}

TEST_CASE("wall pull-off: a root-free part f gives wall_pull_off_n (f + (1 - f) root binding)") {
  DemParams p;
  p.wall_pull_off_n = 0.1;
  p.wall_pull_off_root_free_fraction = 0.0;  // sessions 1-11: all of it scales with the roots
  CHECK(p.wall_pull_off_effective_n(0.3) == Approx(0.1 * 0.3));
  CHECK(p.wall_pull_off_effective_n(-0.5) == 0.0);  // a negative binding counts as none
  p.wall_pull_off_root_free_fraction = 0.7;
  CHECK(p.wall_pull_off_effective_n(0.3) == Approx(0.1 * (0.7 + 0.3 * 0.3)));
  CHECK(p.wall_pull_off_effective_n(0.0) == Approx(0.07));
  CHECK(p.wall_pull_off_effective_n(2.0) == Approx(0.1 * (0.7 + 0.3 * 2.0)));
  // A nominal plug keeps the calibrated pull-off whatever f (HU et al. 2022's pull-out).
  for (double f : {0.0, 0.25, 0.5, 0.9, 1.0}) {
    p.wall_pull_off_root_free_fraction = f;
    CHECK(p.wall_pull_off_effective_n(1.0) == Approx(0.1));
  }
  p.wall_pull_off_root_free_fraction = 1.0;  // all of it substrate: no root dependence
  CHECK(p.wall_pull_off_effective_n(0.25) == Approx(0.1));
}

TEST_CASE("DEM params: wall_pull_off_root_free_fraction read from 0 to 1 and bad values named") {
  CHECK(dem_params_from_json({{"wall_pull_off_root_free_fraction", 0.4}}).wall_pull_off_root_free_fraction == 0.4);
  CHECK(dem_params_from_json({{"wall_pull_off_root_free_fraction", 0}}).wall_pull_off_root_free_fraction == 0.0);
  CHECK(dem_params_from_json({{"wall_pull_off_root_free_fraction", 1}}).wall_pull_off_root_free_fraction == 1.0);
  for (const nlohmann::json& bad : {nlohmann::json(-0.1), nlohmann::json(1.5), nlohmann::json("half")}) {
    CAPTURE(bad.dump());
    CHECK_THROWS_WITH(dem_params_from_json({{"wall_pull_off_root_free_fraction", bad}}, "p.json"),
                      Catch::Contains("p.json: wall_pull_off_root_free_fraction"));
  }
}

TEST_CASE("a poorly rooted plug comes out torn or not at all when the wall pull-off does not scale with its roots") {
  // Issue #17: rowfeed dem --depth 34 --clamp-start 4 --seed 1 --root-binding 0.25 (HU et al.
  // 2022's path, the default 1139-particle plug; docs/dem.md, "Why S1 never happens"). With the
  // pull-off scaled by the roots (f = 0) the weak plug's wall lets go and it comes out (mass
  // lost 0.194, pull-out 0.56 N); with f = 1 the wall holds it and the needles tear through it
  // (mass lost 0.452, S2, pull-out 1.45 N). Session 12 had it stay in the cell (S1, mass lost
  // 0.629) while the needles still started inside the particles standing above the plug's top
  // (session 13: the approach); on the machine's deeper grip the weak plugs still stay (8 of 8,
  // docs/dem.md). Two picks, about 10 s in Release.
  static PackingCache cache;
  PlugSetup s;
  s.params.drop_open_s = 0.0;  // the outcome is decided before the drop
  s.packing = cache.get(s.params, CellGeometry::for_tray(72), 1);
  s.seedling.moisture_pct = 40.0;
  s.seedling.root_binding = 0.25;
  s.seedling.height_mm = 50.0;
  s.seedling.seed = 1;
  const plant::PickConditions c = hu2022_conditions(72, 34.0, 4.0);
  s.params.wall_pull_off_root_free_fraction = 0.0;
  const PickResult scaled = run_pick(s, c);
  CHECK(scaled.lifted);
  CHECK(scaled.mass_lost_fraction < 0.3);
  s.params.wall_pull_off_root_free_fraction = 1.0;
  const PickResult floor = run_pick(s, c);
  CHECK((floor.broken || !floor.lifted));  // not lifted whole
  CHECK(floor.mass_lost_fraction > 0.35);
  CHECK(floor.pull_out_force_n > 2.0 * scaled.pull_out_force_n);  // the wall holds harder
}

TEST_CASE("config/dem_s1.json: the default plug with a wall pull-off that does not scale with the roots") {
  std::ifstream in(std::string(ROWFEED_SOURCE_DIR) + "/config/dem_s1.json");
  REQUIRE(in);
  const DemParams s1 = dem_params_from_json(nlohmann::json::parse(in), "config/dem_s1.json");
  const DemParams dflt;
  CHECK(s1.wall_pull_off_root_free_fraction == 1.0);
  CHECK(dflt.wall_pull_off_root_free_fraction == 0.0);  // the default keeps sessions 1-11's scaling
  // A nominal plug: the same pull-off (so HU et al. 2022's calibrated pull-out) and the same plug.
  CHECK(s1.wall_pull_off_effective_n(1.0) == dflt.wall_pull_off_effective_n(1.0));
  CHECK(s1.wall_pull_off_n == dflt.wall_pull_off_n);
  CHECK(s1.target_particles == dflt.target_particles);
  CHECK(s1.bond_tensile_pa == dflt.bond_tensile_pa);
  // A poorly rooted plug (HU et al. 2022's pick failures): its wall holds as a nominal one's.
  CHECK(s1.wall_pull_off_effective_n(0.3) == Approx(dflt.wall_pull_off_n));
  CHECK(dflt.wall_pull_off_effective_n(0.3) == Approx(0.3 * dflt.wall_pull_off_n));
}

TEST_CASE("the needles start clear of every particle: an approach from above the highest particle top") {
  // Issue #17 (docs/dem.md, "The needles' start and what throws particles", session 13): HU et al.
  // 2022's path starts with the tips at the plug's top (the 98th percentile of z + r), and on
  // the default plug of seed 4 two needles started 1.00 and 0.85 mm inside particles standing
  // above it, which they threw out at 7.5 m/s within four steps. With the approach the needles
  // start above the highest particle top by the clearance: no particle is nearer than that to
  // a needle (the capsules lie above the plane z = top + clearance, every particle below the
  // top; 1e-9 mm for rounding). The fastest particle over the first 10 ms then stays below
  // what a kinematic needle can throw: (1 + e) times its fastest tip speed, 1.6 x 1.5 x 280 mm/s
  // = 672 mm/s (the approach's STEP blend peaks at 1.5 x its mean, the entry speed), with the
  // roots' wall pull-off off: its onset at the start pulls particles resting on the wall in at
  // up to ~1 m/s, which is not the needles' doing. The default plug, seed 4, 10 ms of the path:
  // about 2 s in Release.
  static PackingCache cache;
  PlugSetup s;
  s.params.drop_open_s = 0.0;
  s.params.wall_pull_off_n = 0.0;
  s.packing = cache.get(s.params, CellGeometry::for_tray(72), 4);
  s.seedling.seed = 4;
  plant::PickConditions c = hu2022_conditions(72, 34.0, 4.0);
  std::vector<plant::NeedleSample> first;
  for (const auto& q : c.path)
    if (q.t_s <= 0.010) first.push_back(q);
  c.path = first;

  const PickResult with = run_pick(s, c);
  CHECK(with.approach_mm > 0.0);
  CHECK(with.approach_s == Approx(with.approach_mm / 280.0).epsilon(0.05));
  CHECK(with.needle_start_gap_mm >= s.params.approach_clearance_mm - 1e-9);
  CHECK(with.entry_max_speed_mm_s < 1.6 * 1.5 * 280.0);

  s.params.approach_clearance_mm = 0.0;  // off: the path's first pose, as before session 13
  const PickResult without = run_pick(s, c);
  CHECK(without.approach_mm == 0.0);
  CHECK(without.needle_start_gap_mm < -0.8);  // 1.00 mm inside a particle
  CHECK(without.entry_max_speed_mm_s > 3000.0);
  CHECK(without.entry_max_speed_t_s < 1e-4);  // in the first steps
}

TEST_CASE("the approach continues a moving path at its own speed and a path from rest in a STEP blend") {
  // prepend_approach through run_pick's outputs: the approach's length is the raise over the
  // larger of the path's first speed and the entry speed.
  static PackingCache cache;
  PlugSetup s;
  s.params = small_plug();
  s.params.drop_open_s = 0.0;
  s.packing = cache.get(s.params, CellGeometry::for_tray(72), 7);
  plant::PickConditions c = hu2022_conditions(72, 34.0, 4.0);
  c.insertion_speed_mm_s = 200.0;
  // A path already descending at 400 mm/s, tips at the plug's top at t = 0: the approach is
  // that speed continued back.
  c.path.clear();
  for (int k = 0; k <= 5; ++k) {
    plant::NeedleSample q;
    q.t_s = 1e-3 * k;
    q.tip_depth_mm = 0.4 * k;
    q.tip_gap_mm = 23.91;
    q.needle_angle_deg = 11.0;
    c.path.push_back(q);
  }
  const PickResult moving = run_pick(s, c);
  REQUIRE(moving.approach_mm > 0.0);
  CHECK(moving.approach_s == Approx(moving.approach_mm / 400.0).epsilon(1e-9));
  CHECK(moving.needle_start_gap_mm >= s.params.approach_clearance_mm - 1e-9);
  // Already clear (the tips 10 mm above the top): no approach.
  for (auto& q : c.path) q.tip_depth_mm -= 10.0;
  const PickResult clear = run_pick(s, c);
  CHECK(clear.approach_mm == 0.0);
  CHECK(clear.approach_s == 0.0);
  CHECK(clear.needle_start_gap_mm > 5.0);
}
