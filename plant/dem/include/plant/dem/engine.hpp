#pragma once
/// \file The particle engine: spheres in structure-of-arrays form, Hertz normal force with
/// restitution damping, tangential history spring with Coulomb cap, CDT rolling friction,
/// SJKR cohesion, breakable parallel-bond-like springs, plane walls and moving capsules,
/// a half Verlet list from a sorted linked-cell build, velocity-Verlet integration.
/// Internally SI (m, kg, s). Single-threaded and allocation-free in step() once warm:
/// force sums run in a fixed order, so a run is bit-reproducible.
#include <cstdint>
#include <utility>
#include <vector>

#include "plant/dem/params.hpp"

namespace rowfeed::plant::dem {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

/// Effective contact constants of a material pair (Hertz-Mindlin as LIGGGHTS `hertz`).
struct PairLaw {
  double e_star_pa = 0.0;  ///< 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
  double g_star_pa = 0.0;  ///< 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2
  double beta = 0.0;       ///< ln e / sqrt(ln^2 e + pi^2)
  double friction = 0.0;
  double rolling_friction = 0.0;
  double cohesion_j_m3 = 0.0;
  double pull_off_n = 0.0;
  // ContactLaw::hysteretic only: k1 = k1_pre * R* (k1_factor E*), k2 = k2_ratio * k1, the
  // dashpot 2 zeta sqrt(m* k2) while the spring pushes.
  double k1_pre = 0.0;
  double k2_ratio = 1.0;
  double zeta = 0.0;
  static PairLaw make(const Material& a, const Material& b, const PairCoefficients& c,
                      const HystereticLaw& h = {});
};

/// The step an engine takes when not given one, for smallest particle radius r_min_m: dt_s if
/// set, else dt_fraction_of_rayleigh * Rayleigh time * sqrt(inertia_scale); with the
/// hysteretic law at most dt_fraction_of_contact * pi sqrt(m*/k2) of the smallest particle
/// against a particle, the cell and a needle (R* <= r_min).
double time_step_s(const DemParams& p, double r_min_m);

/// A half space wall: a point p is inside when dot(n, p) >= offset_m; moves with vel_m_s.
struct Plane {
  Vec3 n{0, 0, 1};
  double offset_m = 0.0;
  Vec3 vel_m_s{};
  bool active = true;
};

/// A needle: segment a-b (m) with radius (m), moving rigidly with vel_m_s.
struct Capsule {
  Vec3 a{}, b{};
  double radius_m = 1e-3;
  Vec3 vel_m_s{};
  bool active = true;
};

/// The instruction set the force kernels run on here: "avx512f", "avx2" or "sse2", the choice
/// the loader makes among their clones. Each gives the same bits (no fused multiply-add).
const char* force_kernel_isa();

class Engine {
 public:
  /// dt_s > 0 fixes the step; 0 derives it from the Rayleigh time of the smallest particle.
  Engine(const DemParams& params, double dt_s = 0.0);

  /// Replace all particles (m, m); velocities start at zero.
  void set_particles(const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<double>& z, const std::vector<double>& r);
  /// Keep only particles with keep[i] != 0 (drops the contact history; bonds between kept
  /// particles stay, renumbered).
  void keep_particles(const std::vector<char>& keep);

  /// The cell's five walls (floor + four sides, extended upward).
  void set_cell(const CellGeometry& cell);
  int add_plane(const Plane& p);
  Plane& plane(int k) { return planes_[static_cast<std::size_t>(k)]; }
  int add_capsule(const Capsule& c);
  Capsule& capsule(int k) { return capsules_[static_cast<std::size_t>(k)]; }
  /// Force the particles exerted on a wall object during the last step, N.
  Vec3 plane_force_n(int k) const { return obj_force_[static_cast<std::size_t>(k)]; }
  Vec3 capsule_force_n(int k) const {
    return obj_force_[planes_.size() + static_cast<std::size_t>(k)];
  }

  /// SJKR k multiplier for particle-particle contacts (moisture).
  void set_cohesion_scale(double s) { cohesion_scale_ = s; }
  /// Adhesion of particle-plane contacts (SJKR k J/m^3, constant pull-off N), all planes.
  void set_plane_adhesion(double cohesion_j_m3, double pull_off_n) {
    pc_.cohesion_j_m3 = cohesion_j_m3;
    pc_.pull_off_n = pull_off_n;
  }

  /// A bond between i and j at their present distance; strengths in Pa; zone = root zone id.
  void add_bond(int i, int j, double tensile_pa, double shear_pa, int zone);

  /// Hysteretic law: at the first step every touching contact (particle pairs, planes) takes
  /// its overlap then as permanent set, delta_p = delta, so it starts at zero force on its
  /// stiff branch (a plug settled under another law, or pressed in its tray, does not spring
  /// apart); no effect with the hertz law.
  void start_plastically_set() { preset_plastic_ = hys_; }

  void step();
  double dt_s() const { return dt_; }
  double time_s() const { return time_; }
  std::uint64_t steps() const { return steps_; }
  std::size_t size() const { return r.size(); }

  // Particle state (SoA), SI. m is the inertial mass (DemParams::inertia_scale times rho V).
  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty, tz, r, m, inv_m,
      inv_i;
  /// Physical mass rho V, kg (what the outcome's mass fractions weigh).
  double mass_kg(std::size_t i) const { return m[i] / params_.inertia_scale; }

  // Statistics.
  double kinetic_energy_j() const;
  std::size_t contact_count() const;  ///< particle-particle pairs with overlap > 0
  /// Fastest particle speed now, m/s.
  double max_speed_m_s() const;
  /// Hysteretic law: the largest overlap (m) particle pair (i, j) has reached in this contact;
  /// 0 when they are not listed or apart (or with the hertz law).
  double pair_max_overlap_m(int i, int j) const;
  /// Normal force magnitudes (N) and overlaps (m) of touching particle pairs, appended.
  void collect_contacts(std::vector<double>& force_n, std::vector<double>& overlap_m) const;
  /// Pairs (i < j) touching now (overlap > 0), appended.
  void touching_pairs(std::vector<std::pair<int, int>>& out) const;
  std::size_t bonds_total() const { return b_i_.size(); }
  std::size_t bonds_broken() const { return bonds_broken_; }
  const std::vector<int>& bond_i() const { return b_i_; }
  const std::vector<int>& bond_j() const { return b_j_; }
  const std::vector<char>& bond_alive() const { return b_alive_; }
  std::size_t neighbour_builds() const { return builds_; }
  std::size_t bytes_allocated() const;

 private:
  void compute_forces();
  // compute_forces() in parts, in the order they add to the sums.
  void clear_forces();  // gravity, no torque
  // Particle-particle contacts and root bonds; Batch picks the kernels' precision (double for
  // EngineKind::reference, float for fast), Hys the hysteretic law.
  template <class Batch, bool Hys>
  void pair_forces();
  template <class Batch>
  void bond_forces();
  struct WallGather;    // wall and needle contacts in touch, batched for the wall kernel
  void plane_forces(WallGather& g);
  void capsule_forces(WallGather& g);
  void build_neighbours();
  void reset_wall_history();  // springs (and delta_max) of every particle x wall object, zeroed
  bool needs_rebuild();  // also notes the drift when the list stays
  bool have_list() const { return nb_off_.size() == r.size() + 1 && x0_.size() == r.size(); }
  /// Whether displacements since the build, ranging over [lo, hi] per axis (m), call for a
  /// rebuild.
  bool moved_past_skin(const double lo[3], const double hi[3]) const;
  void note_drift(const double lo[3], const double hi[3]);

  DemParams params_;
  PairLaw pp_, pn_, pc_;
  double dt_ = 0.0;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  bool primed_ = false;
  bool hys_ = false;  // ContactLaw::hysteretic
  bool preset_plastic_ = false;  // start_plastically_set() pending
  void preset_plastic_history();
  double cohesion_scale_ = 1.0;
  double skin_ = 0.0;
  double r_max_ = 0.0;
  std::vector<double> weight_;  // rho g V per particle, N

  // Half Verlet list in CSR form: neighbours of i are nb_j_[nb_off_[i] .. nb_off_[i+1]).
  std::vector<std::size_t> nb_off_, nb_off_old_;
  std::vector<int> nb_j_, nb_j_old_;
  std::vector<double> shear_, shear_old_;  // 3 per pair: tangential spring displacement
  std::vector<double> dmax_, dmax_old_;    // hysteretic law: largest overlap per pair (m)
  std::vector<double> pair_fn_, pair_ov_;  // last normal force (N), overlap (m)
  std::vector<double> pair_reff_, pair_damp_;  // per listed pair: R*, normal damping prefactor
  std::vector<double> x0_, y0_, z0_;       // positions at the last build
  std::vector<int> bin_of_, bin_start_, bin_order_, tmp_;
  std::vector<double> bin_xyzr_;  // x, y, z, r per bin slot, m
  std::size_t builds_ = 0;

  std::vector<Plane> planes_;
  std::vector<Capsule> capsules_;
  std::vector<double> wall_shear_;  // 3 per particle per wall object
  std::vector<double> wall_dmax_;   // hysteretic law: largest overlap per particle per wall object
  double drift_m_ = 0.0;  // largest displacement component since the last build, m
  // Per plane: the particles (ascending) that may reach it, as of neighbour build `build` and
  // the plane at n, offset_m.
  struct PlaneList {
    bool valid = false;
    std::size_t build = 0;
    Vec3 n{};
    double offset_m = 0.0;
    std::vector<int> near;
  };
  std::vector<PlaneList> plane_lists_;
  // Per capsule: the particles (ascending) that may reach it, as of neighbour build `build`
  // and the capsule at a-b with radius_m.
  struct CapsuleList {
    bool valid = false;
    std::size_t build = 0;
    Vec3 a{}, b{};
    double radius_m = 0.0;
    std::vector<int> near;
  };
  std::vector<CapsuleList> capsule_lists_;
  std::vector<Vec3> obj_force_;

  std::vector<int> b_i_, b_j_, b_zone_;
  std::vector<double> b_kn_, b_ks_, b_gn_, b_gs_, b_area_, b_len0_, b_sig_, b_tau_, b_us_;
  // Per bond: normal force (N) and squared shear force (N^2) at or below which it cannot break.
  std::vector<double> b_fn_safe_, b_fs2_safe_;
  std::vector<char> b_alive_;
  std::size_t bonds_broken_ = 0;
};

}  // namespace rowfeed::plant::dem
