#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>

#include "plant/dem/engine.hpp"
#include "plant/dem/pick.hpp"
#include "common/config_error.hpp"

namespace rowfeed::plant::dem {

namespace {
constexpr double kPi = std::numbers::pi;

double step_blend(double u) {  // RecurDyn STEP: d^2 (3 - 2 d), d clamped to [0, 1]
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(std::size_t n) : p(n) {
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<int>(i);
  }
  int find(int a) {
    while (p[static_cast<std::size_t>(a)] != a) {
      p[static_cast<std::size_t>(a)] = p[static_cast<std::size_t>(p[static_cast<std::size_t>(a)])];
      a = p[static_cast<std::size_t>(a)];
    }
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) p[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// Root-zone map of HU et al. 2022 §2 (Fig. 4): layers A1..A5 of 9 mm from the top, columns
// B1..B6 of 7 mm across the fingers' axis. Relative root density (own reading of the
// text): sparsest B2/B5 and A3, then A2/A4.
constexpr double kLayerWeight[5] = {0.9, 0.6, 0.45, 0.6, 1.0};
constexpr double kColumnWeight[6] = {1.0, 0.5, 0.9, 0.9, 0.5, 1.0};

int zone_of(double x_mm, double z_mm, double top_mm, double offset_x_mm) {
  const int layer = std::clamp(static_cast<int>((top_mm - z_mm) / 9.0), 0, 4);
  const int col = std::clamp(static_cast<int>((x_mm - offset_x_mm + 21.0) / 7.0), 0, 5);
  return layer * 6 + col;
}

// The order a pick's engine holds the packing's particles in: the packing's own for the
// reference engine; for the fast one a Morton (Z-order) curve over the plug, so that
// neighbours in space are near in memory (10 bits an axis over the bounding box; ties keep
// the packing's order). order[e] = packing index of engine particle e.
std::vector<std::size_t> particle_order(const PlugSetup& s) {
  const Packing& pk = *s.packing;
  std::vector<std::size_t> order(pk.size());
  for (std::size_t i = 0; i < pk.size(); ++i) order[i] = i;
  if (s.params.engine != EngineKind::fast || pk.size() < 2) return order;
  double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
  const std::vector<double>* c[3] = {&pk.x_mm, &pk.y_mm, &pk.z_mm};
  for (std::size_t i = 0; i < pk.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], (*c[a])[i]);
      hi[a] = std::max(hi[a], (*c[a])[i]);
    }
  auto spread = [](std::uint64_t v) {  // 10 bits to every third of 30
    v &= 0x3ff;
    v = (v | (v << 16)) & 0x030000FFull;
    v = (v | (v << 8)) & 0x0300F00Full;
    v = (v | (v << 4)) & 0x030C30C3ull;
    v = (v | (v << 2)) & 0x09249249ull;
    return v;
  };
  std::vector<std::uint64_t> code(pk.size());
  for (std::size_t i = 0; i < pk.size(); ++i) {
    std::uint64_t k = 0;
    for (int a = 0; a < 3; ++a) {
      const double u = ((*c[a])[i] - lo[a]) / std::max(hi[a] - lo[a], 1e-12);
      k |= spread(static_cast<std::uint64_t>(std::clamp(u, 0.0, 1.0) * 1023.0)) << a;
    }
    code[i] = k;
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
  return order;
}

Engine make_engine(const PlugSetup& s, const std::vector<std::size_t>& order) {
  if (!s.packing) throw rowfeed::ConfigError("dem: pick without a packing");
  const Packing& pk = *s.packing;
  DemParams ep = s.params;
  ep.particle_cell.cohesion_j_m3 += s.params.wall_adhesion_j_m3 * std::max(s.seedling.root_binding, 0.0);
  ep.particle_cell.pull_off_n += s.params.wall_pull_off_effective_n(s.seedling.root_binding);
  Engine e(ep);
  e.set_cell(pk.cell);
  std::vector<double> x(pk.size()), y(pk.size()), z(pk.size()), r(pk.size());
  std::vector<int> slot(pk.size());  // engine index of packing particle i
  for (std::size_t k = 0; k < pk.size(); ++k) {
    const std::size_t i = order[k];
    slot[i] = static_cast<int>(k);
    x[k] = pk.x_mm[i] * 1e-3;
    y[k] = pk.y_mm[i] * 1e-3;
    z[k] = pk.z_mm[i] * 1e-3;
    r[k] = pk.r_mm[i] * 1e-3;
  }
  e.set_particles(x, y, z, r);
  e.start_plastically_set();  // hysteretic law: the settled overlaps are the permanent set
  e.set_cohesion_scale(s.params.moisture_factor(s.seedling.moisture_pct));
  // Root bonds: near neighbours, probability by zone, strength by root binding and age
  // (taller seedling = older = more root mass; assumed linear around 50 mm). Drawn in the
  // packing's pair order whatever the engine's order, so both engines bond the same pairs.
  const DemParams& p = s.params;
  const double age = std::clamp(0.5 + 0.5 * s.seedling.height_mm / 50.0, 0.25, 2.0);
  const double strength = std::max(s.seedling.root_binding, 0.0) * age;
  SplitMix64 rng{s.seedling.seed ^ 0xB0DDull};
  struct Drawn {
    int i, j, zone;
    double sig, tau;
  };
  std::vector<Drawn> bonds;
  if (strength > 0 && p.bond_probability > 0) {
    for (std::size_t i = 0; i < pk.size(); ++i)
      for (std::size_t j = i + 1; j < pk.size(); ++j) {
        const double dx = pk.x_mm[i] - pk.x_mm[j], dy = pk.y_mm[i] - pk.y_mm[j],
                     dz = pk.z_mm[i] - pk.z_mm[j];
        const double rs = pk.r_mm[i] + pk.r_mm[j];
        const double lim = rs * (1.0 + p.bond_gap_factor);
        if (dx * dx + dy * dy + dz * dz >= lim * lim) continue;
        const int zone = zone_of(0.5 * (pk.x_mm[i] + pk.x_mm[j]), 0.5 * (pk.z_mm[i] + pk.z_mm[j]),
                                 pk.top_mm, s.seedling.offset_x_mm);
        const double w = kLayerWeight[zone / 6] * kColumnWeight[zone % 6];
        const double u = rng.uniform(), v = rng.uniform();
        if (u >= p.bond_probability * w) continue;
        const double scatter = 0.6 + 0.8 * v;  // +-40 % strength scatter
        const int a = slot[i], b = slot[j];
        bonds.push_back({std::min(a, b), std::max(a, b), zone, p.bond_tensile_pa * strength * scatter,
                         p.bond_shear_pa * strength * scatter});
      }
  }
  // Reordered particles: the bonds in the engine's (i, j) order too, for the bond kernel's gathers.
  if (p.engine == EngineKind::fast)
    std::stable_sort(bonds.begin(), bonds.end(),
                     [](const Drawn& a, const Drawn& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  for (const Drawn& b : bonds) e.add_bond(b.i, b.j, b.sig, b.tau, b.zone);
  return e;
}

// The machine's path ends when the tips leave the tray top, with the plug's bottom still
// (cell depth - insertion depth) inside the cell. The arm goes on rising, so continue the
// lift at its last speed (1 ms samples) until the bottom is `lift_mm` up, clear of the rim,
// then bring it to rest in `stop_s` (constant deceleration) and hold as long, so that the
// drop phase starts from a plug at rest on the needles as after the HU et al. 2022 path.
void extend_lift(std::vector<plant::NeedleSample>& path, double lift_mm, double stop_s) {
  if (path.size() < 2 || path.back().lift_mm <= 0.0 || path.back().lift_mm >= lift_mm) return;
  const auto& a = path[path.size() - 2];
  const auto& b = path.back();
  const double dt = b.t_s - a.t_s;
  const double v = dt > 0 && b.lift_mm > a.lift_mm ? (b.lift_mm - a.lift_mm) / dt : 200.0;
  plant::NeedleSample s = b;
  auto push = [&](double t_s, double lift) {
    s.lift_mm = lift;
    s.t_s = t_s;
    path.push_back(s);
  };
  while (s.lift_mm < lift_mm) {
    const double step = std::min(v * 1e-3, lift_mm - s.lift_mm);
    push(s.t_s + step / v, s.lift_mm + step);
  }
  const double t0 = s.t_s, l0 = s.lift_mm;
  for (int k = 1; k <= 50; ++k) {
    const double u = std::min(1.0, k / 25.0);  // 25 samples decelerating, 25 at rest
    push(t0 + k * stop_s / 25.0, l0 + v * stop_s * (u - 0.5 * u * u));
  }
}

// The needles start clear of the plug (DemParams::approach_clearance_mm). The plug's surface
// is as rough as its particles: a few stand up to ~0.6 mm above top_mm (the 98th percentile of
// z + r), and a needle placed with its tip at top_mm can start inside one, which it throws out
// in the first steps (issue #17: 4-7 m/s on HU et al. 2022's path in two seeds of six). When the
// needles' lowest points at the path's first pose (tip z less the needle radius: a needle leans
// out going up) are below the highest particle top plus the clearance, the path gets an
// approach in front: the first pose's gap, angle and lift with the tips raised by the
// shortfall, descending to it along the needles' travel in a cubic (Hermite) blend that starts
// and ends with the path's first descent speed v0, over raise / max(v0, entry speed). A path
// already moving at the entry speed (the machine's) is so continued straight back at that
// speed; one starting from rest (HU et al. 2022's) gets a STEP blend from rest at the entry
// speed on average. The needles' velocity is continuous where the approach meets the path.
// Returns the raise, mm (0: the path is left as it is), and the approach's length.
double prepend_approach(std::vector<plant::NeedleSample>& path, double top_mm, double z_max_mm,
                        double needle_r_mm, double clearance_mm, double entry_speed_mm_s,
                        double& approach_s) {
  approach_s = 0.0;
  if (path.empty() || !(clearance_mm > 0.0)) return 0.0;
  const plant::NeedleSample first = path.front();
  const double lowest = top_mm - first.tip_depth_mm + first.lift_mm - needle_r_mm;
  const double raise = z_max_mm + clearance_mm - lowest;
  if (!(raise > 0.0)) return 0.0;
  double v0 = 0.0;  // the path's first descent speed of the tips, mm/s
  if (path.size() >= 2 && path[1].t_s > first.t_s)
    v0 = std::max(0.0, ((path[1].tip_depth_mm - first.tip_depth_mm) - (path[1].lift_mm - first.lift_mm)) /
                           (path[1].t_s - first.t_s));
  const double v_mean = std::max(v0, entry_speed_mm_s > 0 ? entry_speed_mm_s : 280.0);
  const double t_a = raise / v_mean;
  const int k = std::max(2, static_cast<int>(std::ceil(t_a / 1e-3)));  // ~1 ms samples
  std::vector<plant::NeedleSample> pre;
  pre.reserve(static_cast<std::size_t>(k) + path.size());
  for (int j = 0; j < k; ++j) {
    const double u = static_cast<double>(j) / k;
    const double h01 = u * u * (3.0 - 2.0 * u);               // 0 -> 1
    const double h1 = u * (1.0 - u) * (1.0 - u) + u * u * (u - 1.0);  // h10 + h11: slope v0 at both ends
    plant::NeedleSample s = first;
    s.t_s = first.t_s - t_a + u * t_a;
    s.tip_depth_mm = first.tip_depth_mm - raise + h01 * raise + h1 * t_a * v0;
    pre.push_back(s);
  }
  pre.insert(pre.end(), path.begin(), path.end());
  path.swap(pre);
  approach_s = t_a;
  return raise;
}

struct Pose {
  double depth_mm, gap_mm, angle_deg, lift_mm;
};

Pose pose_at(const std::vector<plant::NeedleSample>& path, std::size_t& cursor, double t) {
  while (cursor + 1 < path.size() && path[cursor + 1].t_s <= t) ++cursor;
  const auto& a = path[cursor];
  if (cursor + 1 >= path.size() || t <= a.t_s)
    return {a.tip_depth_mm, a.tip_gap_mm, a.needle_angle_deg, a.lift_mm};
  const auto& b = path[cursor + 1];
  const double u = (t - a.t_s) / std::max(b.t_s - a.t_s, 1e-12);
  auto lerp = [u](double p, double q) { return p + u * (q - p); };
  return {lerp(a.tip_depth_mm, b.tip_depth_mm), lerp(a.tip_gap_mm, b.tip_gap_mm),
          lerp(a.needle_angle_deg, b.needle_angle_deg), lerp(a.lift_mm, b.lift_mm)};
}

// Needle k: finger f = -1 / +1 along x, two needles per finger at +-offset along y. Tips
// converge: going up a needle leans outward by its angle.
void needle_segment(const Pose& q, int k, double top_mm, const DemParams& p, Vec3& a, Vec3& b) {
  const double f = k < 2 ? -1.0 : 1.0;
  const double yo = (k % 2 == 0 ? -1.0 : 1.0) * p.needle_offset_y_mm;
  const double ang = q.angle_deg * kPi / 180.0;
  const double zt = top_mm - q.depth_mm + q.lift_mm;
  a = Vec3{f * 0.5 * q.gap_mm, yo, zt};
  b = a + p.needle_length_mm * Vec3{f * std::sin(ang), 0.0, std::cos(ang)};
  a = 1e-3 * a;
  b = 1e-3 * b;
}

// Moves the four needle capsules to pose q; a[] holds the previous tips (velocity).
void place_needles(Engine& e, const Pose& q, double top_mm, const DemParams& p, Vec3 (&a)[4]) {
  for (int k = 0; k < 4; ++k) {
    Vec3 an, bn;
    needle_segment(q, k, top_mm, p, an, bn);
    Capsule& c = e.capsule(k);
    c.a = an;
    c.b = bn;
    c.vel_m_s = (1.0 / e.dt_s()) * (an - a[k]);
    a[k] = an;
  }
}

struct DropResult {
  bool released = false;
  double delay_s = 0.0;       // from the needles starting to open to the last touch
  double exit_speed_mm_s = 0.0;  // downward, at the last touch
};

// The drop over the cup (TIAN et al. 2023 step 7: the push rod retracts, the needles rise and the
// plug drops): the plug, the carried cluster only and out of the cell, hangs on the needles;
// they withdraw along the claw's path in reverse (tip depth back to 0, gap back to the entry
// gap) in drop_open_s, while the finger base, a plane just above the plug, holds it back.
// Released when no needle has touched it for 2 ms.
template <class AfterStep>
DropResult drop_phase(Engine& e, const DemParams& p, Pose q, double open_gap_mm, double top_mm,
                      Vec3 (&a)[4], AfterStep&& after_step) {
  for (int k = 0; k < 5; ++k) e.plane(k).active = false;
  // The roots' adhesion was to the cell wall; the finger base only pushes.
  e.set_plane_adhesion(p.particle_cell.cohesion_j_m3, p.particle_cell.pull_off_n);
  double z_top = -1e30;
  for (std::size_t i = 0; i < e.size(); ++i) z_top = std::max(z_top, e.z[i] + e.r[i]);
  e.add_plane(Plane{{0, 0, -1}, -z_top, {}, true});
  DropResult d;
  const double dt = e.dt_s(), gap0 = q.gap_mm, depth0 = q.depth_mm;
  // Tips end 2 mm above the finger base (tip z = top - depth + lift).
  const double depth_out = top_mm + q.lift_mm - z_top * 1e3 - 2.0;
  const auto n = static_cast<std::uint64_t>(std::ceil(p.drop_max_s / dt));
  double last_touch = 0.0, exit_vz = 0.0;
  for (std::uint64_t s = 0; s < n; ++s) {
    const double t = static_cast<double>(s + 1) * dt;
    const double b = step_blend(t / p.drop_open_s);
    q.gap_mm = gap0 + (open_gap_mm - gap0) * b;
    q.depth_mm = depth0 + (depth_out - depth0) * b;
    place_needles(e, q, top_mm, p, a);
    e.step();
    after_step();
    bool touching = false;
    for (int k = 0; k < 4; ++k) {
      const Vec3 f = e.capsule_force_n(k);
      touching = touching || f.x != 0.0 || f.y != 0.0 || f.z != 0.0;
    }
    if (touching) {
      last_touch = t;
      double mv = 0.0, mt = 0.0;
      for (std::size_t i = 0; i < e.size(); ++i) {
        mv += e.mass_kg(i) * e.vz[i];
        mt += e.mass_kg(i);
      }
      exit_vz = mt > 0 ? mv / mt : 0.0;
    } else if (t - last_touch > 2e-3) {
      d.released = true;
      break;
    }
  }
  d.delay_s = last_touch;
  d.exit_speed_mm_s = -exit_vz * 1e3;
  return d;
}

void write_vtk(const std::string& dir, int frame, const Engine& e) {
  char name[64];
  std::snprintf(name, sizeof name, "/plug_%05d.vtk", frame);
  std::ofstream f(dir + name);
  if (!f) throw rowfeed::ConfigError("dem: --vtk: cannot write " + dir + name);
  const std::size_t n = e.size();
  f << "# vtk DataFile Version 3.0\nrowfeed dem plug t=" << e.time_s()
    << "\nASCII\nDATASET POLYDATA\nPOINTS " << n << " double\n";
  for (std::size_t i = 0; i < n; ++i) f << e.x[i] << ' ' << e.y[i] << ' ' << e.z[i] << '\n';
  f << "VERTICES " << n << ' ' << 2 * n << '\n';
  for (std::size_t i = 0; i < n; ++i) f << "1 " << i << '\n';
  f << "POINT_DATA " << n << "\nSCALARS radius double 1\nLOOKUP_TABLE default\n";
  for (std::size_t i = 0; i < n; ++i) f << e.r[i] << '\n';
  f << "VECTORS v double\n";
  for (std::size_t i = 0; i < n; ++i) f << e.vx[i] << ' ' << e.vy[i] << ' ' << e.vz[i] << '\n';
}

void write_vtk_needles(const std::string& dir, int frame, Engine& e, int ncap) {
  char name[64];
  std::snprintf(name, sizeof name, "/needles_%05d.vtk", frame);
  std::ofstream f(dir + name);
  f << "# vtk DataFile Version 3.0\nrowfeed dem needles\nASCII\nDATASET POLYDATA\nPOINTS "
    << 2 * ncap << " double\n";
  for (int k = 0; k < ncap; ++k) {
    const Capsule& c = e.capsule(k);
    f << c.a.x << ' ' << c.a.y << ' ' << c.a.z << '\n' << c.b.x << ' ' << c.b.y << ' ' << c.b.z << '\n';
  }
  f << "LINES " << ncap << ' ' << 3 * ncap << '\n';
  for (int k = 0; k < ncap; ++k) f << "2 " << 2 * k << ' ' << 2 * k + 1 << '\n';
}
}  // namespace

std::vector<plant::NeedleSample> hu2022_path(double depth_mm, double clamp_start_mm,
                                              double speed_mm_s, double needle_angle_deg,
                                              double lift_mm) {
  if (!(depth_mm > 0 && depth_mm < 200))
    throw rowfeed::ConfigError("dem: --depth: expected 0 < mm < 200, got " + std::to_string(depth_mm));
  if (!(clamp_start_mm >= -50.0 && clamp_start_mm <= depth_mm))
    throw rowfeed::ConfigError("dem: --clamp-start: expected -50 <= mm <= depth, got " +
                                    std::to_string(clamp_start_mm));
  if (!(speed_mm_s > 1 && speed_mm_s < 5000))
    throw rowfeed::ConfigError("dem: --speed: expected 1 < mm/s < 5000, got " + std::to_string(speed_mm_s));
  constexpr double kOpen = 23.91, kClosed = 7.15;  // HU et al. 2022 §2: tip distance open/closed
  constexpr double kClampS = 0.2;                   // HU et al. 2022 Table 3: STEP(0.096..0.296)
  constexpr double kHoldS = 0.03, kLiftMmS = 200.0, kSettleS = 0.03;
  const double t_ins = depth_mm / speed_mm_s;
  double lo = 0.0, hi = t_ins;  // t at which depth(t) = clamp start
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (depth_mm * step_blend(mid / t_ins) < clamp_start_mm ? lo : hi) = mid;
  }
  // Negative: the needles began closing above the plug (the machine's recipe starts the rod
  // early), approaching at the mean speed; at t = 0 they are already partly closed.
  const double t_c = clamp_start_mm >= 0 ? hi : clamp_start_mm / speed_mm_s;
  const double t_grip = std::max(t_ins, t_c + kClampS) + kHoldS;
  const double t_lift = lift_mm / kLiftMmS;
  const double t_end = t_grip + t_lift + kSettleS;
  std::vector<plant::NeedleSample> path;
  for (int k = 0;; ++k) {
    const double t = std::min(k * 1e-3, t_end);
    plant::NeedleSample s;
    s.t_s = t;
    s.tip_depth_mm = depth_mm * step_blend(t / t_ins);
    s.tip_gap_mm = kOpen + (kClosed - kOpen) * step_blend((t - t_c) / kClampS);
    s.needle_angle_deg = needle_angle_deg;
    s.lift_mm = lift_mm * step_blend((t - t_grip) / t_lift);
    path.push_back(s);
    if (t >= t_end) break;
  }
  return path;
}

plant::PickConditions hu2022_conditions(int cells, double depth_mm, double clamp_start_mm,
                                         double speed_mm_s) {
  const CellGeometry g = CellGeometry::for_tray(cells);
  plant::PickConditions c;
  c.tray_cells = cells;
  c.cell_top_mm = g.top_mm;
  c.cell_bottom_mm = g.bottom_mm;
  c.cell_depth_mm = g.depth_mm;
  c.needle_diameter_mm = 2.5;  // HU et al. 2022 §2: 2.5 mm needles at 11 deg break the fewest plugs
  c.path = hu2022_path(depth_mm, clamp_start_mm, speed_mm_s);
  c.insertion_depth_mm = depth_mm;
  c.clamp_start_depth_mm = clamp_start_mm;
  c.insertion_speed_mm_s = speed_mm_s;
  return c;
}

PickResult run_pick(const PlugSetup& setup, const plant::PickConditions& cond) {
  const DemParams& p = setup.params;
  std::vector<plant::NeedleSample> path = cond.path;
  if (path.empty())
    path = hu2022_path(cond.insertion_depth_mm > 0 ? cond.insertion_depth_mm : 34.0,
                        cond.clamp_start_depth_mm,
                        cond.insertion_speed_mm_s > 0 ? cond.insertion_speed_mm_s : 280.0);
  const std::vector<std::size_t> order = particle_order(setup);
  Engine e = make_engine(setup, order);
  const Packing& pk = *setup.packing;
  const double top = pk.top_mm;
  if (p.lift_clearance_mm > 0) extend_lift(path, pk.cell.depth_mm + p.lift_clearance_mm, 0.03);
  const double needle_r = 0.5 * cond.needle_diameter_mm * 1e-3;
  for (int k = 0; k < 4; ++k) e.add_capsule(Capsule{{}, {}, needle_r, {}, true});
  const double dt = e.dt_s();
  double z_max_mm = -1e30;  // the highest particle top
  for (std::size_t i = 0; i < pk.size(); ++i) z_max_mm = std::max(z_max_mm, pk.z_mm[i] + pk.r_mm[i]);
  double approach_s = 0.0;
  const double raise_mm =
      prepend_approach(path, top, z_max_mm, needle_r * 1e3, p.approach_clearance_mm,
                       cond.insertion_speed_mm_s > 0 ? cond.insertion_speed_mm_s : 280.0, approach_s);
  // Steps at path times (k0 + s + 1) dt: k0 = 0 without an approach, as before; with one, the
  // step grid extended back (k0 < 0) to the approach's start.
  const std::int64_t k0 =
      raise_mm > 0 ? static_cast<std::int64_t>(std::floor(path.front().t_s / dt)) : 0;
  const double t_start = static_cast<double>(k0) * dt;
  const double t_end = path.back().t_s;
  const auto nsteps = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::ceil(t_end / dt)) - k0);
  double t_grip = t_end;  // first time the arm lifts
  for (const auto& s : path)
    if (s.lift_mm > 0) {
      t_grip = s.t_s;
      break;
    }
  const double lift_final = path.back().lift_mm;

  PickResult res;
  res.particles = static_cast<int>(e.size());
  res.dt_s = dt;
  res.rayleigh_time_s = rayleigh_time_s(pk.r_min_mm * 1e-3, p.particle) * std::sqrt(p.inertia_scale);
  res.root_bonds_total = static_cast<int>(e.bonds_total());
  double mass = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) mass += e.mass_kg(i);

  res.approach_mm = raise_mm;
  res.approach_s = approach_s;

  std::size_t cursor = 0;
  Vec3 a[4], b[4];
  Pose q = pose_at(path, cursor, t_start);
  for (int k = 0; k < 4; ++k) needle_segment(q, k, top, p, a[k], b[k]);
  res.needle_start_gap_mm = 1e30;
  for (int k = 0; k < 4; ++k) {
    const Vec3 ab = b[k] - a[k];
    for (std::size_t i = 0; i < e.size(); ++i) {
      const Vec3 pt{e.x[i], e.y[i], e.z[i]};
      const double tt = std::clamp(dot(pt - a[k], ab) / dot(ab, ab), 0.0, 1.0);
      const Vec3 d = pt - (a[k] + tt * ab);
      res.needle_start_gap_mm =
          std::min(res.needle_start_gap_mm, (std::sqrt(dot(d, d)) - needle_r - e.r[i]) * 1e3);
    }
  }
  const std::size_t window = std::max<std::size_t>(1, static_cast<std::size_t>(1e-3 / dt));
  std::vector<double> ring(window, 0.0);
  double ring_sum = 0.0;
  bool sampled = false;
  int frame = 0;
  double next_frame = 0.0;
  std::vector<double> forces, overlaps;
  double pz_prev = 0.0;
  // ParaView frames every vtk_every_s of simulated time, pick and drop alike.
  auto frames = [&] {
    if (setup.vtk_dir.empty() || e.time_s() + 1e-12 < next_frame) return;
    write_vtk(setup.vtk_dir, frame, e);
    write_vtk_needles(setup.vtk_dir, frame, e, 4);
    ++frame;
    next_frame += setup.vtk_every_s;
  };
  for (std::uint64_t s = 0; s < nsteps; ++s) {
    const double t1 = static_cast<double>(k0 + static_cast<std::int64_t>(s) + 1) * dt;
    q = pose_at(path, cursor, t1);
    place_needles(e, q, top, p, a);
    if (!sampled && t1 >= t_grip) {  // grip complete: the state Figs. 16-21 show
      e.collect_contacts(forces, overlaps);
      res.force_p10_n = percentile(forces, 0.10);
      res.force_p90_n = percentile(forces, 0.90);
      res.overlap_p10_mm = percentile(overlaps, 0.10) * 1e3;
      res.overlap_p90_mm = percentile(overlaps, 0.90) * 1e3;
      res.contacts_per_particle = 2.0 * static_cast<double>(forces.size()) / std::max<double>(1, static_cast<double>(e.size()));
      double gx = 0.0;
      for (int k = 0; k < 4; ++k) gx += std::fabs(e.capsule_force_n(k).x);
      res.grip_force_n = 0.5 * gx;
      sampled = true;
    }
    e.step();
    if (t1 < t_grip) {
      const double v = 1e3 * e.max_speed_m_s();
      if (v > res.entry_max_speed_mm_s) {
        res.entry_max_speed_mm_s = v;
        res.entry_max_speed_t_s = t1;
      }
    }
    double up = 0.0;
    for (int k = 0; k < 4; ++k) up -= e.capsule_force_n(k).z;
    if (p.inertia_scale != 1.0) {
      // With scaled inertia the needles also pay (k - 1) sum m a: take it off, so the
      // pull-out force is what a plug of physical mass needs on the same motion.
      double pz = 0.0;
      for (std::size_t i = 0; i < e.size(); ++i) pz += e.mass_kg(i) * e.vz[i];
      if (s > 0) up -= (p.inertia_scale - 1.0) * (pz - pz_prev) / dt;
      pz_prev = pz;
    }
    ring_sum += up - ring[s % window];
    ring[s % window] = up;
    if (t1 >= t_grip && s + 1 >= window)
      res.pull_out_force_n = std::max(res.pull_out_force_n, ring_sum / static_cast<double>(window));
    frames();
  }
  res.steps = e.steps();
  res.neighbour_builds = e.neighbour_builds();
  res.sim_time_s = e.time_s();
  res.root_bonds_broken = static_cast<int>(e.bonds_broken());

  // The main cluster: bonds + touching pairs; the one held by the needles.
  const std::size_t n = e.size();
  UnionFind uf(n);
  for (std::size_t k = 0; k < e.bonds_total(); ++k)
    if (e.bond_alive()[k]) uf.unite(e.bond_i()[k], e.bond_j()[k]);
  std::vector<std::pair<int, int>> touching;
  e.touching_pairs(touching);
  for (auto [i, j] : touching) uf.unite(i, j);
  std::vector<double> comp_mass(n, 0.0);
  std::vector<char> held(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    comp_mass[static_cast<std::size_t>(uf.find(static_cast<int>(i)))] += e.mass_kg(i);
    const Vec3 pt{e.x[i], e.y[i], e.z[i]};
    for (int k = 0; k < 4; ++k) {
      const Capsule& c = e.capsule(k);
      const Vec3 ab = c.b - c.a;
      const double tt = std::clamp(dot(pt - c.a, ab) / dot(ab, ab), 0.0, 1.0);
      const Vec3 d = pt - (c.a + tt * ab);
      if (std::sqrt(dot(d, d)) < c.radius_m + 1.1 * e.r[i]) held[static_cast<std::size_t>(uf.find(static_cast<int>(i)))] = 1;
    }
  }
  int best = -1;
  for (std::size_t i = 0; i < n; ++i)
    if (held[i] && (best < 0 || comp_mass[i] > comp_mass[static_cast<std::size_t>(best)])) best = static_cast<int>(i);
  // Carried: in the held cluster and risen with the claw (at least half the lift).
  double cm = 0.0, cz = 0.0, cvz = 0.0;
  if (best >= 0)
    for (std::size_t i = 0; i < n; ++i)
      if (uf.find(static_cast<int>(i)) == best &&
          (e.z[i] - pk.z_mm[order[i]] * 1e-3) * 1e3 >= 0.5 * lift_final) {
        cm += e.mass_kg(i);
        cz += e.mass_kg(i) * (e.z[i] - pk.z_mm[order[i]] * 1e-3);  // its own rise
        cvz += e.mass_kg(i) * e.vz[i];
      }
  const double frac = cm / std::max(mass, 1e-30);
  const double rise_mm = cm > 0 ? cz / cm * 1e3 : 0.0;
  res.mass_lost_fraction = 1.0 - frac;
  res.lift_mm = lift_final;
  res.plug_rise_mm = rise_mm;
  // Every carried particle rose at least half the lift, so the carried mass alone decides.
  res.lifted = frac >= p.lifted_mass_fraction;
  res.broken = res.lifted && res.mass_lost_fraction > p.broken_mass_fraction;
  if (res.lifted && !res.broken && p.drop_open_s > 0) {
    std::vector<char> keep(n, 0);
    for (std::size_t i = 0; i < n; ++i)
      keep[i] = uf.find(static_cast<int>(i)) == best &&
                (e.z[i] - pk.z_mm[order[i]] * 1e-3) * 1e3 >= 0.5 * lift_final;
    e.keep_particles(keep);
    const DropResult d = drop_phase(e, p, q, path.front().tip_gap_mm, top, a, frames);
    res.drop_simulated = true;
    res.released = d.released;
    res.release_delay_s = d.delay_s;
    res.release_speed_mm_s = d.exit_speed_mm_s;
    res.sim_time_s = e.time_s();
    res.steps = e.steps();
  } else {
    res.release_speed_mm_s = cm > 0 ? -cvz / cm * 1e3 : 0.0;
  }
  return res;
}

std::vector<std::pair<double, double>> compression_test(const PlugSetup& setup, double max_mm,
                                                        double step_mm, double speed_mm_s) {
  Engine e = make_engine(setup, particle_order(setup));
  for (int k = 1; k <= 4; ++k) e.plane(k).active = false;
  double ext = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) ext = std::max(ext, std::fabs(e.x[i]) + e.r[i]);
  const int left = e.add_plane(Plane{{1, 0, 0}, -ext, {}, true});
  const int right = e.add_plane(Plane{{-1, 0, 0}, -ext, {}, true});
  const double v = 0.5 * speed_mm_s * 1e-3;  // each plate; deformation = total width change
  const double dt = e.dt_s();
  std::vector<std::pair<double, double>> out;
  const std::size_t window = std::max<std::size_t>(1, static_cast<std::size_t>(2e-3 / dt));
  std::vector<double> ring(window, 0.0);
  double next = 0.0;
  const double t_relax = 0.01;  // plates touch, plug relaxes without side walls
  for (std::uint64_t s = 0;; ++s) {
    const double t = static_cast<double>(s) * dt;
    const double travel = std::clamp(v * (t - t_relax), 0.0, 0.5 * max_mm * 1e-3);
    const bool moving = t > t_relax && travel < 0.5 * max_mm * 1e-3;
    for (int k : {left, right}) {
      e.plane(k).offset_m = -ext + travel;
      e.plane(k).vel_m_s = moving ? Vec3{k == left ? v : -v, 0, 0} : Vec3{};
    }
    e.step();
    ring[s % window] =
        0.5 * (std::fabs(e.plane_force_n(left).x) + std::fabs(e.plane_force_n(right).x));
    const double x_mm = 2.0 * travel * 1e3;
    if (s + 1 >= window && x_mm + 1e-9 >= next) {
      double sum = 0.0;
      for (double f : ring) sum += f;
      out.emplace_back(next, sum / static_cast<double>(window));
      next += step_mm;
      if (next > max_mm + 1e-9) break;
    }
  }
  return out;
}

}  // namespace rowfeed::plant::dem
