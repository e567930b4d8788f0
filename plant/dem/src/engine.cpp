#include "plant/dem/engine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <type_traits>

namespace rowfeed::plant::dem {

namespace {
constexpr double kPi = std::numbers::pi;
// 2 sqrt(5/6): LIGGGHTS `hertz` damping prefactor (Tsuji-type, exact restitution).
const double kDampPre = 2.0 * std::sqrt(5.0 / 6.0);
// A plane's list of near particles holds while no particle has drifted further than this many
// skins since the neighbour build.
constexpr double kListDrift = 0.5;
// Neighbour bins are at least cut-off / kBinReach wide and searched kBinReach bins each way
// (2, a 5 x 5 x 5 stencil of half-width bins, tests fewer candidates but was no faster).
constexpr int kBinReach = 1;

// The kernels' shared pieces (LIGGGHTS `tangential history`), written branch-free: both
// sides computed, then selected, so the loops that inline them vectorise with the bits of the
// branching scalar form.
// A tangential spring s turned into the plane normal to n, its length kept, then advanced by
// dt vt.
inline Vec3 advance_spring(Vec3 s, Vec3 n, Vec3 vt, double dt) {
  const double s2 = s.x * s.x + s.y * s.y + s.z * s.z;
  const double sn = s.x * n.x + s.y * n.y + s.z * n.z;
  const double px = s.x - sn * n.x, py = s.y - sn * n.y, pz = s.z - sn * n.z;
  const double p2 = px * px + py * py + pz * pz;
  const double scale = std::sqrt(s2 / p2);
  const double qx = scale * px, qy = scale * py, qz = scale * pz;
  const bool keep = s2 == 0.0, flat = p2 == 0.0;
  return {(keep ? s.x : (flat ? 0.0 : qx)) + dt * vt.x, (keep ? s.y : (flat ? 0.0 : qy)) + dt * vt.y,
          (keep ? s.z : (flat ? 0.0 : qz)) + dt * vt.z};
}
// Relative velocity at the contact of two spheres: v (of i less j) less ws x n, where ws is
// the radius-weighted spin sum; returns its tangential part and sets vn to its normal part.
inline Vec3 contact_velocity(Vec3 v, Vec3 ws, Vec3 n, double& vn) {
  const double rvx = v.x - (ws.y * n.z - ws.z * n.y);
  const double rvy = v.y - (ws.z * n.x - ws.x * n.z);
  const double rvz = v.z - (ws.x * n.y - ws.y * n.x);
  vn = rvx * n.x + rvy * n.y + rvz * n.z;
  return {rvx - vn * n.x, rvy - vn * n.y, rvz - vn * n.z};
}
// The spring's force with damping gt, capped at fmax (Coulomb): past it the spring is
// rescaled to the cap and the damping drops out.
inline Vec3 capped_spring_force(Vec3& sh, double kt, double gt, Vec3 vt, double fmax) {
  const double sh2 = sh.x * sh.x + sh.y * sh.y + sh.z * sh.z;
  const bool slip = kt * kt * sh2 > fmax * fmax;
  const double fs = kt * std::sqrt(sh2);
  const double ratio = fmax / fs;
  const double cap = fs > 0 ? ratio : 0.0;
  const double cx = cap * sh.x, cy = cap * sh.y, cz = cap * sh.z;
  const double stx = -kt * sh.x - gt * vt.x, sty = -kt * sh.y - gt * vt.y,
               stz = -kt * sh.z - gt * vt.z;
  sh.x = slip ? cx : sh.x;
  sh.y = slip ? cy : sh.y;
  sh.z = slip ? cz : sh.z;
  const double kx = -kt * sh.x, ky = -kt * sh.y, kz = -kt * sh.z;
  return {slip ? kx : stx, slip ? ky : sty, slip ? kz : stz};
}

// Touching particle pairs gathered for pair_kernel(): inputs, then what it writes.
struct PairBatch {
  using Real = double;
  static constexpr int kLanes = 64;
  std::size_t k[kLanes];  // index in the neighbour list
  int i[kLanes], j[kLanes];
  // In: separation i - j and its square (m, m^2), radii (m), relative velocity (m/s), radius-
  // weighted spin sum and spin difference (m/s, 1/s), tangential spring (m), R* (m), damping
  // prefactor, effective rolling inertia (kg m^2).
  double dx[kLanes], dy[kLanes], dz[kLanes], d2[kLanes], ri[kLanes], rj[kLanes];
  double vx[kLanes], vy[kLanes], vz[kLanes];
  double wsx[kLanes], wsy[kLanes], wsz[kLanes], wrx[kLanes], wry[kLanes], wrz[kLanes];
  double shx[kLanes], shy[kLanes], shz[kLanes];  // in and out
  double reff[kLanes], damp[kLanes], ieff[kLanes];
  double dmax[kLanes];  // hysteretic law: largest overlap so far (m), in and out
  // Out: force on i (N), torques on i and j (N m), normal force (N), overlap (m).
  double fx[kLanes], fy[kLanes], fz[kLanes];
  double tix[kLanes], tiy[kLanes], tiz[kLanes], tjx[kLanes], tjy[kLanes], tjz[kLanes];
  double fn[kLanes], ov[kLanes];
};

// The particle-particle law's constants for one force pass.
struct PairLawConsts {
  double coh = 0.0, es = 0.0, gs = 0.0, damp_t_over_n = 0.0, friction = 0.0, rolling = 0.0,
         dt = 0.0;
  // Hysteretic law: k1 = k1_pre R*, k2 = k2_ratio k1, delta_p = plastic delta_max with
  // plastic = 1 - 1/k2_ratio; the dashpot 2 zeta sqrt(m* k2) = zeta_damp * damp sqrt(k2),
  // damp being the per-pair Hertz prefactor -2 sqrt(5/6) beta sqrt(2 E* m*).
  double k1_pre = 0.0, k2_ratio = 1.0, plastic = 0.0, zeta_damp = 0.0;
};


// Hertz-Mindlin (or, Hys, the hysteretic normal spring) + SJKR + CDT of lanes [0, count),
// branch-free so the loop vectorises; a lane's result is bit for bit what a pair-by-pair
// scalar loop gives.
template <bool Hys>
inline __attribute__((always_inline)) void pair_kernel_body(PairBatch& b, int count,
                                                           const PairLawConsts& c) {
  const double kn_pre = 4.0 / 3.0 * c.es;
  for (int l = 0; l < count; ++l) {
    const double ri = b.ri[l], rj = b.rj[l], d2 = b.d2[l];
    const double rs = ri + rj;
    const double d = std::sqrt(d2);
    const double inv_d = 1.0 / d;
    const double ov = rs - d;
    const double nx = b.dx[l] * inv_d, ny = b.dy[l] * inv_d, nz = b.dz[l] * inv_d;  // j to i
    const double reff = b.reff[l];
    double vn;
    const Vec3 vt = contact_velocity({b.vx[l], b.vy[l], b.vz[l]}, {b.wsx[l], b.wsy[l], b.wsz[l]},
                                     {nx, ny, nz}, vn);
    const double vtx = vt.x, vty = vt.y, vtz = vt.z;
    const double sq = std::sqrt(reff * ov);
    const double kn = kn_pre * sq;
    const double gn = b.damp[l] * std::sqrt(sq);  // -2 sqrt(5/6) beta sqrt(2 E* sq m*)
    double fn_el;
    if constexpr (Hys) {
      // hysteretic_spring() spelt out as selects, which GCC if-converts (the std::max/min
      // form left this loop scalar: "control flow in loop").
      const double k1 = c.k1_pre * reff, k2 = c.k2_ratio * k1;
      const double dm0 = b.dmax[l];
      const double dmax = dm0 > ov ? dm0 : ov;
      b.dmax[l] = dmax;
      const double load = k1 * ov, unload = k2 * (ov - c.plastic * dmax);
      const double sp = unload < load ? unload : load;
      const double dash = c.zeta_damp * b.damp[l] * std::sqrt(k2) * vn;
      const double pushed = sp - dash;
      fn_el = sp > 0.0 ? pushed : 0.0;
    } else {
      fn_el = kn * ov - gn * vn;
    }
    // SJKR: k times the area of the lens circle of two overlapping spheres.
    const double area =
        -kPi / 4.0 * ((d - ri - rj) * (d + ri - rj) * (d - ri + rj) * (d + rs)) / d2;
    const double fn_coh = fn_el - c.coh * area;
    const double fn = c.coh > 0 ? fn_coh : fn_el;
    const double kt = 8.0 * c.gs * sq;
    const double gt = c.damp_t_over_n * gn;  // sqrt(8 G* / 2 E*) times the normal damping
    Vec3 sh = advance_spring({b.shx[l], b.shy[l], b.shz[l]}, {nx, ny, nz}, {vtx, vty, vtz}, c.dt);
    const Vec3 ft = capped_spring_force(sh, kt, gt, {vtx, vty, vtz}, c.friction * std::fabs(fn));
    const double shx = sh.x, shy = sh.y, shz = sh.z, ftx = ft.x, fty = ft.y, ftz = ft.z;
    b.shx[l] = shx;
    b.shy[l] = shy;
    b.shz[l] = shz;
    b.fn[l] = fn;
    b.ov[l] = ov;
    b.fx[l] = fn * nx + ftx;
    b.fy[l] = fn * ny + fty;
    b.fz[l] = fn * nz + ftz;
    // torque_i = -ri n x ft, torque_j = -rj n x ft
    const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    const double tix = -ri * cx, tiy = -ri * cy, tiz = -ri * cz;
    const double tjx = -rj * cx, tjy = -rj * cy, tjz = -rj * cz;
    // CDT rolling resistance, capped so it cannot reverse the relative spin within one step.
    const double wrx = b.wrx[l], wry = b.wry[l], wrz = b.wrz[l];
    const double w2 = wrx * wrx + wry * wry + wrz * wrz;
    const double wm = std::sqrt(w2);
    const double tr = std::min(c.rolling * std::fabs(fn) * reff, wm * b.ieff[l] / c.dt);
    const double tw = tr / wm;
    const bool roll = (c.rolling > 0) & (w2 > 0);
    const double rix = tix - tw * wrx, riy = tiy - tw * wry, riz = tiz - tw * wrz;
    const double rjx = tjx + tw * wrx, rjy = tjy + tw * wry, rjz = tjz + tw * wrz;
    b.tix[l] = roll ? rix : tix;
    b.tiy[l] = roll ? riy : tiy;
    b.tiz[l] = roll ? riz : tiz;
    b.tjx[l] = roll ? rjx : tjx;
    b.tjy[l] = roll ? rjy : tjy;
    b.tjz[l] = roll ? rjz : tjz;
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void pair_kernel(PairBatch& b, int count,
                                                                               const PairLawConsts& c) {
  pair_kernel_body<false>(b, count, c);
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void pair_kernel_hys(
    PairBatch& b, int count, const PairLawConsts& c) {
  pair_kernel_body<true>(b, count, c);
}

// A block of consecutive bonds' changing inputs for bond_kernel(), and its results.
struct BondBatch {
  using Real = double;
  static constexpr int kLanes = 64;
  // In: separation i - j (m), radius-weighted spin sum (m/s), relative velocity (m/s), shear
  // spring (m, in and out).
  double dx[kLanes], dy[kLanes], dz[kLanes], wsx[kLanes], wsy[kLanes], wsz[kLanes];
  double vx[kLanes], vy[kLanes], vz[kLanes], usx[kLanes], usy[kLanes], usz[kLanes];
  // Out: force on i (N), n x (tangential force) (N; torque_i = -r_i c), broken now.
  double fx[kLanes], fy[kLanes], fz[kLanes], cx[kLanes], cy[kLanes], cz[kLanes];
  bool broken[kLanes];
};

// The same block's constants, read in place: rest length (m), stiffnesses (N/m), dampings
// (N s/m), area (m^2), strengths (Pa), force bounds below which it cannot break (N, N^2).
struct BondConsts {
  const double *len0, *kn, *ks, *gn, *gs, *area, *sig, *tau, *fn_safe, *fs2_safe;
};

// Normal and shear spring of each bond with damping, and whether it breaks this step (then
// its spring is not updated and it exerts nothing). Branch-free like pair_kernel().
__attribute__((target_clones("avx512f", "avx2", "default"))) void bond_kernel(
    BondBatch& b, const BondConsts& k, int count, double dt) {
  const double* __restrict len0 = k.len0;
  const double* __restrict kn = k.kn;
  const double* __restrict ksp = k.ks;
  const double* __restrict gnp = k.gn;
  const double* __restrict gsp = k.gs;
  const double* __restrict areap = k.area;
  const double* __restrict sig = k.sig;
  const double* __restrict taup = k.tau;
  const double* __restrict fn_safe = k.fn_safe;
  const double* __restrict fs2_safe = k.fs2_safe;
  for (int l = 0; l < count; ++l) {
    const double dx = b.dx[l], dy = b.dy[l], dz = b.dz[l];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double nx = dx / d, ny = dy / d, nz = dz / d;
    double vn;
    const Vec3 vt = contact_velocity({b.vx[l], b.vy[l], b.vz[l]}, {b.wsx[l], b.wsy[l], b.wsz[l]},
                                     {nx, ny, nz}, vn);
    const double vtx = vt.x, vty = vt.y, vtz = vt.z;
    const double stretch = d - len0[l];  // > 0: tension
    const Vec3 us = advance_spring({b.usx[l], b.usy[l], b.usz[l]}, {nx, ny, nz}, {vtx, vty, vtz}, dt);
    const double usx = us.x, usy = us.y, usz = us.z;
    const double fn_el = kn[l] * stretch;
    const double ks = ksp[l];
    const double fsx = -ks * usx, fsy = -ks * usy, fsz = -ks * usz;
    const double a = areap[l];
    const double fs2 = fsx * fsx + fsy * fsy + fsz * fsz;
    const double sigma = fn_el / a, tau = std::sqrt(fs2) / a;
    b.broken[l] = ((fn_el > fn_safe[l]) & (sigma > sig[l])) |
                  ((fs2 > fs2_safe[l]) & (tau > taup[l]));
    b.usx[l] = usx;
    b.usy[l] = usy;
    b.usz[l] = usz;
    const double fnv = -fn_el - gnp[l] * vn;
    const double gs = gsp[l];
    const double ftx = fsx - gs * vtx, fty = fsy - gs * vty, ftz = fsz - gs * vtz;
    b.fx[l] = fnv * nx + fsx - gs * vtx;
    b.fy[l] = fnv * ny + fsy - gs * vty;
    b.fz[l] = fnv * nz + fsz - gs * vtz;
    b.cx[l] = ny * ftz - nz * fty;
    b.cy[l] = nz * ftx - nx * ftz;
    b.cz[l] = nx * fty - ny * ftx;
  }
}

// Particle-wall (plane or needle) contacts in touch, gathered for wall_kernel().
struct WallBatch {
  static constexpr int kLanes = 64;
  std::size_t hk[kLanes], obj[kLanes];  // history slot (wall object x particle), wall object
  int i[kLanes];
  // In: normal from the wall into the particle, overlap (m), R* (m), cohesion area (m^2),
  // particle velocity less the wall's (m/s), spin (1/s), radius (m), mass (kg), inverse
  // moment of inertia (1/(kg m^2)), tangential spring (m, in and out), and the pair law.
  double nx[kLanes], ny[kLanes], nz[kLanes], ov[kLanes], reff[kLanes], area[kLanes];
  double vx[kLanes], vy[kLanes], vz[kLanes], wx[kLanes], wy[kLanes], wz[kLanes];
  double r[kLanes], m[kLanes], inv_i[kLanes], shx[kLanes], shy[kLanes], shz[kLanes];
  double es[kLanes], gs[kLanes], beta[kLanes], friction[kLanes], rolling[kLanes], coh[kLanes],
      pull_off[kLanes];
  // Hysteretic law only: k1 / R* (N/m^2), k2 / k1, 2 zeta, largest overlap (m, in and out).
  double k1_pre[kLanes], k2_ratio[kLanes], zeta2[kLanes], dmax[kLanes];
  // Out: force (N) and torque (N m) on the particle.
  double fx[kLanes], fy[kLanes], fz[kLanes], tx[kLanes], ty[kLanes], tz[kLanes];
};

// Hertz-Mindlin with restitution damping (or, Hys, the hysteretic normal spring), SJKR and
// constant pull-off adhesion, CDT rolling resistance of each wall contact; branch-free like
// pair_kernel().
template <bool Hys>
inline __attribute__((always_inline)) void wall_kernel_body(WallBatch& b, int count, double dt) {
  for (int l = 0; l < count; ++l) {
    const double nx = b.nx[l], ny = b.ny[l], nz = b.nz[l], ov = b.ov[l], reff = b.reff[l];
    const double wx = b.wx[l], wy = b.wy[l], wz = b.wz[l], r = b.r[l];
    const double es = b.es[l], gs = b.gs[l];
    const double rvx = b.vx[l] - r * (wy * nz - wz * ny);
    const double rvy = b.vy[l] - r * (wz * nx - wx * nz);
    const double rvz = b.vz[l] - r * (wx * ny - wy * nx);
    const double vn = rvx * nx + rvy * ny + rvz * nz;
    const double vtx = rvx - vn * nx, vty = rvy - vn * ny, vtz = rvz - vn * nz;
    const double sq = std::sqrt(reff * ov);
    const double kn = 4.0 / 3.0 * es * sq;
    const double gn = -kDampPre * b.beta[l] * std::sqrt(2.0 * es * sq * b.m[l]);
    double fn;
    if constexpr (Hys) {
      // As in pair_kernel_body(): selects, so the loop if-converts.
      const double k1 = b.k1_pre[l] * reff, k2 = b.k2_ratio[l] * k1;
      const double dm0 = b.dmax[l];
      const double dmax = dm0 > ov ? dm0 : ov;
      b.dmax[l] = dmax;
      const double load = k1 * ov, unload = k2 * (ov - (1.0 - 1.0 / b.k2_ratio[l]) * dmax);
      const double sp = unload < load ? unload : load;
      const double dash = b.zeta2[l] * std::sqrt(b.m[l] * k2) * vn;
      const double pushed = sp - dash;
      fn = (sp > 0.0 ? pushed : 0.0) - (b.coh[l] * b.area[l] + b.pull_off[l]);
    } else {
      fn = kn * ov - gn * vn - (b.coh[l] * b.area[l] + b.pull_off[l]);
    }
    const double kt = 8.0 * gs * sq;
    const double gt = std::sqrt(4.0 * gs / es) * gn;
    Vec3 sh = advance_spring({b.shx[l], b.shy[l], b.shz[l]}, {nx, ny, nz}, {vtx, vty, vtz}, dt);
    const Vec3 ft = capped_spring_force(sh, kt, gt, {vtx, vty, vtz}, b.friction[l] * std::fabs(fn));
    const double shx = sh.x, shy = sh.y, shz = sh.z, ftx = ft.x, fty = ft.y, ftz = ft.z;
    b.shx[l] = shx;
    b.shy[l] = shy;
    b.shz[l] = shz;
    b.fx[l] = fn * nx + ftx;
    b.fy[l] = fn * ny + fty;
    b.fz[l] = fn * nz + ftz;
    // torque = (-r n) x ft
    const double ax = -r * nx, ay = -r * ny, az = -r * nz;
    const double tqx = ay * ftz - az * fty, tqy = az * ftx - ax * ftz, tqz = ax * fty - ay * ftx;
    // CDT rolling resistance, capped so it cannot reverse the spin within one step.
    const double w2 = wx * wx + wy * wy + wz * wz;
    const double wm = std::sqrt(w2);
    const double cap_r = wm / (dt * b.inv_i[l]);
    const double tr = std::min(b.rolling[l] * std::fabs(fn) * reff, cap_r);
    const double tw = tr / wm;
    const bool roll = (b.rolling[l] > 0) & (w2 > 0);
    const double rx = tqx - tw * wx, ry = tqy - tw * wy, rz = tqz - tw * wz;
    b.tx[l] = roll ? rx : tqx;
    b.ty[l] = roll ? ry : tqy;
    b.tz[l] = roll ? rz : tqz;
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void wall_kernel(WallBatch& b,
                                                                               int count,
                                                                               double dt) {
  wall_kernel_body<false>(b, count, dt);
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void wall_kernel_hys(WallBatch& b,
                                                                                   int count,
                                                                                   double dt) {
  wall_kernel_body<true>(b, count, dt);
}

// ---- fast engine (EngineKind::fast): the same laws in single precision ----------------
// Positions, velocities, springs' storage and the force sums stay double; what a lane needs
// is formed in double in the gather (separations, and the two differences that cancel:
// (ri + rj)^2 - d^2 for the overlap and d^2 - L0^2 for a bond's stretch) and only then
// rounded to float, so no float subtraction loses the small overlap or stretch.

struct PairBatchF {
  using Real = float;
  static constexpr int kLanes = 64;
  std::size_t k[kLanes];
  int i[kLanes], j[kLanes];
  // In: as PairBatch, plus gap2 = (ri + rj)^2 - d^2 > 0 (m^2).
  float dx[kLanes], dy[kLanes], dz[kLanes], d2[kLanes], gap2[kLanes], ri[kLanes], rj[kLanes];
  float vx[kLanes], vy[kLanes], vz[kLanes];
  float wsx[kLanes], wsy[kLanes], wsz[kLanes], wrx[kLanes], wry[kLanes], wrz[kLanes];
  float shx[kLanes], shy[kLanes], shz[kLanes];
  float reff[kLanes], damp[kLanes], ieff[kLanes];
  float dmax[kLanes];  // hysteretic law: largest overlap so far (m), in and out
  float fx[kLanes], fy[kLanes], fz[kLanes];
  float tix[kLanes], tiy[kLanes], tiz[kLanes], tjx[kLanes], tjy[kLanes], tjz[kLanes];
  float fn[kLanes], ov[kLanes];
};

// pair_kernel() in float; the overlap as gap2 / (ri + rj + d) (no cancellation).
template <bool Hys>
inline __attribute__((always_inline)) void pair_kernel_f_body(PairBatchF& b, int count,
                                                             const PairLawConsts& cd) {
  const float k1_pre = static_cast<float>(cd.k1_pre), k2_ratio = static_cast<float>(cd.k2_ratio),
              plastic = static_cast<float>(cd.plastic), zeta_damp = static_cast<float>(cd.zeta_damp);
  const float coh = static_cast<float>(cd.coh), gs = static_cast<float>(cd.gs),
              dto = static_cast<float>(cd.damp_t_over_n), mu = static_cast<float>(cd.friction),
              mur = static_cast<float>(cd.rolling), dt = static_cast<float>(cd.dt);
  const float kn_pre = static_cast<float>(4.0 / 3.0 * cd.es), inv_dt = static_cast<float>(1.0 / cd.dt);
  const bool rolling_on = cd.rolling > 0;
  constexpr float kPiQ = static_cast<float>(kPi / 4.0);
  for (int l = 0; l < count; ++l) {
    const float ri = b.ri[l], rj = b.rj[l], d2 = b.d2[l];
    const float rs = ri + rj;
    const float d = std::sqrt(d2);
    const float inv_d = 1.0f / d;
    const float ov = b.gap2[l] / (rs + d);
    const float nx = b.dx[l] * inv_d, ny = b.dy[l] * inv_d, nz = b.dz[l] * inv_d;
    const float reff = b.reff[l];
    const float rvx = b.vx[l] - (b.wsy[l] * nz - b.wsz[l] * ny);
    const float rvy = b.vy[l] - (b.wsz[l] * nx - b.wsx[l] * nz);
    const float rvz = b.vz[l] - (b.wsx[l] * ny - b.wsy[l] * nx);
    const float vn = rvx * nx + rvy * ny + rvz * nz;
    const float vtx = rvx - vn * nx, vty = rvy - vn * ny, vtz = rvz - vn * nz;
    const float sq = std::sqrt(reff * ov);
    const float kn = kn_pre * sq;
    const float gn = b.damp[l] * std::sqrt(sq);
    float fn_el;
    if constexpr (Hys) {
      const float k1 = k1_pre * reff, k2 = k2_ratio * k1;
      const float dmax = std::max(b.dmax[l], ov);
      b.dmax[l] = dmax;
      const float spring = std::max(std::min(k1 * ov, k2 * (ov - plastic * dmax)), 0.0f);
      const float dash = zeta_damp * b.damp[l] * std::sqrt(k2) * vn;
      fn_el = spring > 0.0f ? spring - dash : 0.0f;
    } else {
      fn_el = kn * ov - gn * vn;
    }
    // The lens circle's area, -(d - rs) written as ov.
    const float area = kPiQ * (ov * (d + ri - rj) * (d - ri + rj) * (d + rs)) / d2;
    const float fn = fn_el - coh * area;
    const float kt = 8.0f * gs * sq;
    const float gt = dto * gn;
    // advance_spring
    float sx = b.shx[l], sy = b.shy[l], sz = b.shz[l];
    {
      const float s2 = sx * sx + sy * sy + sz * sz;
      const float sn = sx * nx + sy * ny + sz * nz;
      const float px = sx - sn * nx, py = sy - sn * ny, pz = sz - sn * nz;
      const float p2 = px * px + py * py + pz * pz;
      const float scale = std::sqrt(s2 / p2);
      const bool keep = s2 == 0.0f, flat = p2 == 0.0f;
      sx = (keep ? sx : (flat ? 0.0f : scale * px)) + dt * vtx;
      sy = (keep ? sy : (flat ? 0.0f : scale * py)) + dt * vty;
      sz = (keep ? sz : (flat ? 0.0f : scale * pz)) + dt * vtz;
    }
    // capped_spring_force
    const float fmax = mu * std::fabs(fn);
    const float sh2 = sx * sx + sy * sy + sz * sz;
    const bool slip = kt * kt * sh2 > fmax * fmax;
    const float fs = kt * std::sqrt(sh2);
    const float cap = fs > 0 ? fmax / fs : 0.0f;
    const float stx = -kt * sx - gt * vtx, sty = -kt * sy - gt * vty, stz = -kt * sz - gt * vtz;
    sx = slip ? cap * sx : sx;
    sy = slip ? cap * sy : sy;
    sz = slip ? cap * sz : sz;
    const float ftx = slip ? -kt * sx : stx, fty = slip ? -kt * sy : sty, ftz = slip ? -kt * sz : stz;
    b.shx[l] = sx;
    b.shy[l] = sy;
    b.shz[l] = sz;
    b.fn[l] = fn;
    b.ov[l] = ov;
    b.fx[l] = fn * nx + ftx;
    b.fy[l] = fn * ny + fty;
    b.fz[l] = fn * nz + ftz;
    const float cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    const float tix = -ri * cx, tiy = -ri * cy, tiz = -ri * cz;
    const float tjx = -rj * cx, tjy = -rj * cy, tjz = -rj * cz;
    const float wrx = b.wrx[l], wry = b.wry[l], wrz = b.wrz[l];
    const float w2 = wrx * wrx + wry * wry + wrz * wrz;
    const float wm = std::sqrt(w2);
    const float tr = std::min(mur * std::fabs(fn) * reff, wm * b.ieff[l] * inv_dt);
    const float tw = tr / wm;
    const bool roll = rolling_on & (w2 > 0);
    b.tix[l] = roll ? tix - tw * wrx : tix;
    b.tiy[l] = roll ? tiy - tw * wry : tiy;
    b.tiz[l] = roll ? tiz - tw * wrz : tiz;
    b.tjx[l] = roll ? tjx + tw * wrx : tjx;
    b.tjy[l] = roll ? tjy + tw * wry : tjy;
    b.tjz[l] = roll ? tjz + tw * wrz : tjz;
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void pair_kernel_f(PairBatchF& b, int count,
                                                                                 const PairLawConsts& cd) {
  pair_kernel_f_body<false>(b, count, cd);
}
__attribute__((target_clones("avx512f", "avx2", "default"))) void pair_kernel_f_hys(
    PairBatchF& b, int count, const PairLawConsts& cd) {
  pair_kernel_f_body<true>(b, count, cd);
}

struct BondBatchF {
  using Real = float;
  static constexpr int kLanes = 64;
  // In: separation i - j (m), dd = d^2 - L0^2 (m^2), radius-weighted spin sum, relative
  // velocity, shear spring (in and out).
  float dx[kLanes], dy[kLanes], dz[kLanes], dd[kLanes], wsx[kLanes], wsy[kLanes], wsz[kLanes];
  float vx[kLanes], vy[kLanes], vz[kLanes], usx[kLanes], usy[kLanes], usz[kLanes];
  float fx[kLanes], fy[kLanes], fz[kLanes], cx[kLanes], cy[kLanes], cz[kLanes];
  bool broken[kLanes];
};

// bond_kernel() in float; the stretch as dd / (d + L0).
__attribute__((target_clones("avx512f", "avx2", "default"))) void bond_kernel_f(
    BondBatchF& b, const BondConsts& k, int count, double dt_d) {
  const float dt = static_cast<float>(dt_d);
  for (int l = 0; l < count; ++l) {
    const float dx = b.dx[l], dy = b.dy[l], dz = b.dz[l];
    const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
    const float inv_d = 1.0f / d;
    const float nx = dx * inv_d, ny = dy * inv_d, nz = dz * inv_d;
    const float rvx = b.vx[l] - (b.wsy[l] * nz - b.wsz[l] * ny);
    const float rvy = b.vy[l] - (b.wsz[l] * nx - b.wsx[l] * nz);
    const float rvz = b.vz[l] - (b.wsx[l] * ny - b.wsy[l] * nx);
    const float vn = rvx * nx + rvy * ny + rvz * nz;
    const float vtx = rvx - vn * nx, vty = rvy - vn * ny, vtz = rvz - vn * nz;
    const float len0 = static_cast<float>(k.len0[l]);
    const float stretch = b.dd[l] / (d + len0);
    float ux = b.usx[l], uy = b.usy[l], uz = b.usz[l];
    {
      const float s2 = ux * ux + uy * uy + uz * uz;
      const float sn = ux * nx + uy * ny + uz * nz;
      const float px = ux - sn * nx, py = uy - sn * ny, pz = uz - sn * nz;
      const float p2 = px * px + py * py + pz * pz;
      const float scale = std::sqrt(s2 / p2);
      const bool keep = s2 == 0.0f, flat = p2 == 0.0f;
      ux = (keep ? ux : (flat ? 0.0f : scale * px)) + dt * vtx;
      uy = (keep ? uy : (flat ? 0.0f : scale * py)) + dt * vty;
      uz = (keep ? uz : (flat ? 0.0f : scale * pz)) + dt * vtz;
    }
    const float fn_el = static_cast<float>(k.kn[l]) * stretch;
    const float ks = static_cast<float>(k.ks[l]);
    const float fsx = -ks * ux, fsy = -ks * uy, fsz = -ks * uz;
    const float a = static_cast<float>(k.area[l]);
    const float fs2 = fsx * fsx + fsy * fsy + fsz * fsz;
    b.broken[l] = (fn_el > static_cast<float>(k.sig[l]) * a) | (fs2 > static_cast<float>(k.tau[l]) * a * (static_cast<float>(k.tau[l]) * a));
    b.usx[l] = ux;
    b.usy[l] = uy;
    b.usz[l] = uz;
    const float fnv = -fn_el - static_cast<float>(k.gn[l]) * vn;
    const float gs = static_cast<float>(k.gs[l]);
    const float ftx = fsx - gs * vtx, fty = fsy - gs * vty, ftz = fsz - gs * vtz;
    b.fx[l] = fnv * nx + ftx;
    b.fy[l] = fnv * ny + fty;
    b.fz[l] = fnv * nz + ftz;
    b.cx[l] = ny * ftz - nz * fty;
    b.cy[l] = nz * ftx - nx * ftz;
    b.cz[l] = nx * fty - ny * ftx;
  }
}
}  // namespace

const char* force_kernel_isa() {
  // The priority of the target_clones resolver: the widest the CPU has.
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return "avx512f";
  if (__builtin_cpu_supports("avx2")) return "avx2";
  return "sse2";
}

PairLaw PairLaw::make(const Material& a, const Material& b, const PairCoefficients& c,
                      const HystereticLaw& h) {
  PairLaw l;
  const double ea = a.youngs_pa(), eb = b.youngs_pa();
  l.e_star_pa = 1.0 / ((1 - a.poisson * a.poisson) / ea + (1 - b.poisson * b.poisson) / eb);
  l.g_star_pa = 1.0 / (2 * (2 - a.poisson) * (1 + a.poisson) / ea +
                       2 * (2 - b.poisson) * (1 + b.poisson) / eb);
  const double le = std::log(c.restitution);
  l.beta = le / std::sqrt(le * le + kPi * kPi);
  l.friction = c.friction;
  l.rolling_friction = c.rolling_friction;
  l.cohesion_j_m3 = c.cohesion_j_m3;
  l.pull_off_n = c.pull_off_n;
  l.k1_pre = h.k1_factor * l.e_star_pa;
  l.k2_ratio = h.k2_over_k1 > 0 ? h.k2_over_k1 : 1.0 / (c.restitution * c.restitution);
  l.zeta = h.damping_ratio;
  return l;
}

double time_step_s(const DemParams& p, double r_min_m) {
  if (p.dt_s > 0) return p.dt_s;
  double dt = p.dt_fraction_of_rayleigh * rayleigh_time_s(r_min_m, p.particle) * std::sqrt(p.inertia_scale);
  if (p.contact_law == ContactLaw::hysteretic) {
    const double m = p.inertia_scale * p.particle.density_kg_m3 * 4.0 / 3.0 * kPi * r_min_m * r_min_m * r_min_m;
    // (law, m*, R*): against a particle of its size, the cell, a needle (R* < r_min).
    const std::pair<PairLaw, double> laws[] = {
        {PairLaw::make(p.particle, p.particle, p.particle_particle, p.hysteretic), 0.5},
        {PairLaw::make(p.particle, p.cell, p.particle_cell, p.hysteretic), 1.0},
        {PairLaw::make(p.particle, p.needle, p.particle_needle, p.hysteretic), 1.0}};
    for (const auto& [law, f] : laws) {
      const double k2 = law.k2_ratio * law.k1_pre * f * r_min_m;
      dt = std::min(dt, p.hysteretic.dt_fraction_of_contact * kPi * std::sqrt(f * m / k2));
    }
  }
  return dt;
}

Engine::Engine(const DemParams& params, double dt_s)
    : params_(params),
      pp_(PairLaw::make(params.particle, params.particle, params.particle_particle, params.hysteretic)),
      pn_(PairLaw::make(params.particle, params.needle, params.particle_needle, params.hysteretic)),
      pc_(PairLaw::make(params.particle, params.cell, params.particle_cell, params.hysteretic)),
      dt_(dt_s),
      hys_(params.contact_law == ContactLaw::hysteretic) {}

void Engine::reset_wall_history() {
  const std::size_t slots = r.size() * (planes_.size() + capsules_.size());
  wall_shear_.assign(3 * slots, 0.0);
  wall_dmax_.assign(hys_ ? slots : 0, 0.0);
}

void Engine::set_particles(const std::vector<double>& px, const std::vector<double>& py,
                           const std::vector<double>& pz, const std::vector<double>& pr) {
  plane_lists_.clear();
  capsule_lists_.clear();
  const std::size_t n = pr.size();
  x = px;
  y = py;
  z = pz;
  r = pr;
  for (auto* v : {&vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz})
    v->assign(n, 0.0);
  m.resize(n);
  weight_.resize(n);
  inv_m.resize(n);
  inv_i.resize(n);
  double r_min = 1e30;
  r_max_ = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double mass = params_.particle.density_kg_m3 * 4.0 / 3.0 * kPi * r[i] * r[i] * r[i];
    weight_[i] = params_.gravity_m_s2 * mass;
    m[i] = params_.inertia_scale * mass;
    inv_m[i] = 1.0 / m[i];
    inv_i[i] = 1.0 / (0.4 * params_.rotational_inertia_scale * m[i] * r[i] * r[i]);
    r_min = std::min(r_min, r[i]);
    r_max_ = std::max(r_max_, r[i]);
  }
  if (n == 0) r_min = 1e-3;
  skin_ = params_.skin_mm > 0 ? params_.skin_mm * 1e-3 : 0.4 * r_min;
  if (dt_ <= 0.0) dt_ = time_step_s(params_, r_min);
  reset_wall_history();
  nb_off_.assign(n + 1, 0);
  nb_j_.clear();
  shear_.clear();
  dmax_.clear();
  primed_ = false;
  b_i_.clear(); b_j_.clear(); b_zone_.clear(); b_kn_.clear(); b_ks_.clear(); b_gn_.clear();
  b_gs_.clear(); b_area_.clear(); b_len0_.clear(); b_sig_.clear(); b_tau_.clear();
  b_fn_safe_.clear(); b_fs2_safe_.clear();
  b_us_.clear(); b_alive_.clear();
  bonds_broken_ = 0;
}

void Engine::keep_particles(const std::vector<char>& keep) {
  plane_lists_.clear();
  capsule_lists_.clear();
  std::vector<int> new_index(r.size(), -1);
  std::size_t k = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!keep[i]) continue;
    new_index[i] = static_cast<int>(k);
    for (auto* v : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &r, &m, &weight_, &inv_m, &inv_i})
      (*v)[k] = (*v)[i];
    ++k;
  }
  for (auto* v : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &r, &m, &weight_, &inv_m, &inv_i})
    v->resize(k);
  for (auto* v : {&fx, &fy, &fz, &tx, &ty, &tz}) v->assign(k, 0.0);
  // Bonds between two kept particles survive, renumbered; the rest go (not counted broken).
  std::size_t nb = 0;
  for (std::size_t b = 0; b < b_i_.size(); ++b) {
    const int i = new_index[static_cast<std::size_t>(b_i_[b])], j = new_index[static_cast<std::size_t>(b_j_[b])];
    if (i < 0 || j < 0) continue;
    b_i_[nb] = i; b_j_[nb] = j; b_zone_[nb] = b_zone_[b]; b_kn_[nb] = b_kn_[b]; b_ks_[nb] = b_ks_[b];
    b_gn_[nb] = b_gn_[b]; b_gs_[nb] = b_gs_[b]; b_area_[nb] = b_area_[b]; b_len0_[nb] = b_len0_[b];
    b_sig_[nb] = b_sig_[b]; b_tau_[nb] = b_tau_[b]; b_alive_[nb] = b_alive_[b];
    b_fn_safe_[nb] = b_fn_safe_[b]; b_fs2_safe_[nb] = b_fs2_safe_[b];
    for (int c = 0; c < 3; ++c) b_us_[3 * nb + c] = b_us_[3 * b + c];
    ++nb;
  }
  for (auto* v : {&b_i_, &b_j_, &b_zone_}) v->resize(nb);
  for (auto* v : {&b_kn_, &b_ks_, &b_gn_, &b_gs_, &b_area_, &b_len0_, &b_sig_, &b_tau_,
                  &b_fn_safe_, &b_fs2_safe_})
    v->resize(nb);
  b_us_.resize(3 * nb);
  b_alive_.resize(nb);
  reset_wall_history();
  nb_off_.assign(k + 1, 0);
  nb_j_.clear();
  shear_.clear();
  dmax_.clear();
  primed_ = false;
}

void Engine::set_cell(const CellGeometry& cell) {
  plane_lists_.clear();
  capsule_lists_.clear();
  planes_.clear();
  const double h = cell.depth_mm * 1e-3;
  const double b = 0.5 * cell.bottom_mm * 1e-3, t = 0.5 * cell.top_mm * 1e-3;
  const double s = (t - b) / h;  // outward spread per height
  const double c = 1.0 / std::sqrt(1.0 + s * s);
  planes_.push_back(Plane{{0, 0, 1}, 0.0, {}, true});
  // Side x = b + s z, inside when -x + s z >= -b.
  planes_.push_back(Plane{{-c, 0, s * c}, -b * c, {}, true});
  planes_.push_back(Plane{{c, 0, s * c}, -b * c, {}, true});
  planes_.push_back(Plane{{0, -c, s * c}, -b * c, {}, true});
  planes_.push_back(Plane{{0, c, s * c}, -b * c, {}, true});
  reset_wall_history();
}

int Engine::add_plane(const Plane& p) {
  plane_lists_.clear();
  capsule_lists_.clear();
  // Wall history is indexed planes first, then capsules: keep it consistent.
  planes_.push_back(p);
  reset_wall_history();
  return static_cast<int>(planes_.size()) - 1;
}

int Engine::add_capsule(const Capsule& c) {
  plane_lists_.clear();
  capsule_lists_.clear();
  capsules_.push_back(c);
  reset_wall_history();
  return static_cast<int>(capsules_.size()) - 1;
}

void Engine::add_bond(int i, int j, double tensile_pa, double shear_pa, int zone) {
  const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
  const double dx = x[ui] - x[uj], dy = y[ui] - y[uj], dz = z[ui] - z[uj];
  const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double rb = params_.bond_radius_factor * std::min(r[ui], r[uj]);
  const double area = kPi * rb * rb;
  const double kn = params_.bond_modulus_pa * area / (r[ui] + r[uj]);
  const double ks = params_.bond_shear_ratio * kn;
  const double ms = m[ui] * m[uj] / (m[ui] + m[uj]);
  b_i_.push_back(std::min(i, j));
  b_j_.push_back(std::max(i, j));
  b_zone_.push_back(zone);
  b_kn_.push_back(kn);
  b_ks_.push_back(ks);
  b_gn_.push_back(2.0 * params_.bond_damping_ratio * std::sqrt(kn * ms));
  b_gs_.push_back(2.0 * params_.bond_damping_ratio * std::sqrt(ks * ms));
  b_area_.push_back(area);
  b_len0_.push_back(len);
  b_sig_.push_back(tensile_pa);
  b_tau_.push_back(shear_pa);
  // Division and sqrt round monotonically and area > 0, so below these bounds the stress tests
  // in compute_forces() cannot pass and need not be evaluated; each bound is checked here with
  // the very operations of the test, and an unusable one (-inf) keeps the full test.
  const double inf = std::numeric_limits<double>::infinity();
  const double shrink = 1.0 - 1e-12;
  double fn_safe = tensile_pa * area * shrink;
  if (!(area > 0.0) || !(fn_safe / area <= tensile_pa)) fn_safe = -inf;
  const double fs_safe = shear_pa * area * shrink;
  double fs2_safe = fs_safe * fs_safe;
  if (!(area > 0.0) || !(fs_safe >= 0.0) || !(std::sqrt(fs2_safe) / area <= shear_pa))
    fs2_safe = -inf;
  b_fn_safe_.push_back(fn_safe);
  b_fs2_safe_.push_back(fs2_safe);
  b_us_.insert(b_us_.end(), {0.0, 0.0, 0.0});
  b_alive_.push_back(1);
}

bool Engine::needs_rebuild() {
  if (!have_list()) return true;
  const std::size_t n = r.size();
  double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
  for (std::size_t i = 0; i < n; ++i) {
    const double d[3] = {x[i] - x0_[i], y[i] - y0_[i], z[i] - z0_[i]};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], d[a]);
      hi[a] = std::max(hi[a], d[a]);
    }
  }
  if (moved_past_skin(lo, hi)) return true;
  note_drift(lo, hi);
  return false;
}

bool Engine::moved_past_skin(const double lo[3], const double hi[3]) const {
  // The half list stays valid while no pair has closed in by more than the skin. Measuring
  // displacements from a common translation c (the midrange) keeps that bound, |d_i - d_j|
  // <= |d_i - c| + |d_j - c| <= skin, and spares the rebuilds a rigidly lifted plug would
  // otherwise cost every skin/2 of travel. Walls and needles are not in the list.
  const double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]), cz = 0.5 * (lo[2] + hi[2]);
  const double lim = 0.25 * skin_ * skin_;  // (skin/2)^2
  // Rounding is monotone, so no particle's |d - c| on an axis exceeds the larger of hi - c and
  // c - lo as computed: when that corner passes, every particle passes (the usual case at
  // rest) and the loop below would say the same. A NaN or inf bound falls through to it.
  const double ex = std::max(hi[0] - cx, cx - lo[0]), ey = std::max(hi[1] - cy, cy - lo[1]),
               ez = std::max(hi[2] - cz, cz - lo[2]);
  if (ex * ex + ey * ey + ez * ez <= lim) return false;
  const std::size_t n = r.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - x0_[i] - cx, dy = y[i] - y0_[i] - cy, dz = z[i] - z0_[i] - cz;
    if (dx * dx + dy * dy + dz * dz > lim) return true;
  }
  return false;
}

void Engine::note_drift(const double lo[3], const double hi[3]) {
  drift_m_ = 0.0;
  for (int a = 0; a < 3; ++a) drift_m_ = std::max({drift_m_, -lo[a], hi[a]});
}

void Engine::build_neighbours() {
  ++builds_;
  drift_m_ = 0.0;
  const std::size_t n = r.size();
  double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
  for (std::size_t i = 0; i < n; ++i) {
    lo[0] = std::min(lo[0], x[i]); hi[0] = std::max(hi[0], x[i]);
    lo[1] = std::min(lo[1], y[i]); hi[1] = std::max(hi[1], y[i]);
    lo[2] = std::min(lo[2], z[i]); hi[2] = std::max(hi[2], z[i]);
  }
  // Bins at least cut-off / kBinReach wide, searched kBinReach bins each way. The list holds
  // every pair in reach whatever the binning, so the results do not depend on it.
  const double cut = 2.0 * r_max_ + skin_;
  // A particle flung far from the plug must not blow up the bin grid: at most 8 bins a
  // particle (wider bins only cost candidates, never pairs).
  const double max_bins = std::max(64.0, 8.0 * static_cast<double>(n));
  double bin_min = cut / kBinReach;
  int dim[3];
  double cs[3];
  for (;;) {
    double cells = 1.0;
    for (int a = 0; a < 3; ++a) {
      const double ext = std::max(hi[a] - lo[a], 1e-12);
      dim[a] = static_cast<int>(std::fmin(std::fmax(ext / bin_min, 1.0), 1 << 20));  // NaN: 1
      cs[a] = std::max(bin_min, ext / dim[a]);
      cells *= dim[a];
    }
    if (cells <= max_bins) break;
    bin_min *= 1.25;
  }
  const int nbins = dim[0] * dim[1] * dim[2];
  bin_of_.resize(n);
  bin_start_.assign(static_cast<std::size_t>(nbins) + 1, 0);
  auto coord = [&](double v, int a) {
    return std::clamp(static_cast<int>((v - lo[a]) / cs[a]), 0, dim[a] - 1);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const int b = (coord(z[i], 2) * dim[1] + coord(y[i], 1)) * dim[0] + coord(x[i], 0);
    bin_of_[i] = b;
    ++bin_start_[static_cast<std::size_t>(b) + 1];
  }
  for (int b = 0; b < nbins; ++b) bin_start_[b + 1] += bin_start_[b];
  bin_order_.resize(n);
  tmp_.assign(bin_start_.begin(), bin_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)  // counting sort: ascending i inside each bin
    bin_order_[static_cast<std::size_t>(tmp_[static_cast<std::size_t>(bin_of_[i])]++)] =
        static_cast<int>(i);

  // Positions and radii in bin order (x, y, z, r per slot): the stencil walk then reads
  // memory in sequence.
  bin_xyzr_.resize(4 * n);
  for (std::size_t s = 0; s < n; ++s) {
    const auto j = static_cast<std::size_t>(bin_order_[s]);
    bin_xyzr_[4 * s] = x[j];
    bin_xyzr_[4 * s + 1] = y[j];
    bin_xyzr_[4 * s + 2] = z[j];
    bin_xyzr_[4 * s + 3] = r[j];
  }

  std::swap(nb_off_, nb_off_old_);
  std::swap(nb_j_, nb_j_old_);
  std::swap(shear_, shear_old_);
  std::swap(dmax_, dmax_old_);
  const bool have_old = nb_off_old_.size() == n + 1;
  nb_off_.assign(n + 1, 0);
  nb_j_.clear();
  tmp_.resize(n);  // one particle's candidates: at most all the others
  const double* __restrict slot = bin_xyzr_.data();
  const int* __restrict order = bin_order_.data();
  const int* __restrict start = bin_start_.data();
  int* __restrict cand = tmp_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = coord(x[i], 0), cy = coord(y[i], 1), cz = coord(z[i], 2);
    const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
    const int ii = static_cast<int>(i);
    std::size_t c = 0;
    for (int kz = std::max(cz - kBinReach, 0); kz <= std::min(cz + kBinReach, dim[2] - 1); ++kz)
      for (int ky = std::max(cy - kBinReach, 0); ky <= std::min(cy + kBinReach, dim[1] - 1);
           ++ky) {
        // The bins along x of one row are adjacent slots.
        const int row = (kz * dim[1] + ky) * dim[0];
        const int s0 = start[row + std::max(cx - kBinReach, 0)];
        const int s1 = start[row + std::min(cx + kBinReach, dim[0] - 1) + 1];
        for (int s = s0; s < s1; ++s) {
          // Branch-free: whether j > i and whether it is in reach are both hard to predict.
          const double* q = slot + 4 * s;
          const double dx = xi - q[0], dy = yi - q[1], dz = zi - q[2];
          const double rc = ri + q[3] + skin_;
          const int j = order[s];
          cand[c] = j;
          c += static_cast<std::size_t>((j > ii) & (dx * dx + dy * dy + dz * dz < rc * rc));
        }
      }
    std::sort(cand, cand + c);  // list order independent of the binning
    nb_j_.insert(nb_j_.end(), cand, cand + c);
    nb_off_[i + 1] = nb_j_.size();
  }
  // Carry the tangential history (and delta_max) over: both lists are sorted by (i, j).
  shear_.assign(3 * nb_j_.size(), 0.0);
  dmax_.assign(hys_ ? nb_j_.size() : 0, 0.0);
  const bool carry_dmax = hys_ && dmax_old_.size() == nb_j_old_.size();
  if (have_old && !shear_old_.empty()) {
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t a = nb_off_old_[i];
      const std::size_t ae = nb_off_old_[i + 1];
      for (std::size_t k = nb_off_[i]; k < nb_off_[i + 1] && a < ae; ++k) {
        while (a < ae && nb_j_old_[a] < nb_j_[k]) ++a;
        if (a < ae && nb_j_old_[a] == nb_j_[k]) {
          shear_[3 * k] = shear_old_[3 * a];
          shear_[3 * k + 1] = shear_old_[3 * a + 1];
          shear_[3 * k + 2] = shear_old_[3 * a + 2];
          if (carry_dmax) dmax_[k] = dmax_old_[a];
        }
      }
    }
  }
  pair_fn_.assign(nb_j_.size(), 0.0);
  pair_ov_.assign(nb_j_.size(), 0.0);
  // What a pair's law needs of its two particles, once per build instead of every step.
  pair_reff_.resize(nb_j_.size());
  pair_damp_.resize(nb_j_.size());
  const double damp = -kDampPre * pp_.beta * std::sqrt(2.0 * pp_.e_star_pa);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = nb_off_[i]; k < nb_off_[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(nb_j_[k]);
      pair_reff_[k] = r[i] * r[j] / (r[i] + r[j]);
      pair_damp_[k] = damp * std::sqrt(m[i] * m[j] / (m[i] + m[j]));
    }
  x0_ = x;
  y0_ = y;
  z0_ = z;
}

// Walls and needles: a contact apart clears its spring at once; those in touch are batched
// in (wall, particle) order and applied in that order.
struct Engine::WallGather {
  explicit WallGather(Engine& engine) : e(engine) {}
  Engine& e;
  WallBatch wb;  // filled before it is read
  int lanes = 0;

  // The batch through wall_kernel(), its results into the springs and sums in batch order.
  void flush() {
    if (lanes == 0) return;
    if (e.hys_) wall_kernel_hys(wb, lanes, e.dt_);
    else wall_kernel(wb, lanes, e.dt_);
    for (int l = 0; l < lanes; ++l) {
      const auto i = static_cast<std::size_t>(wb.i[l]);
      const std::size_t hk = wb.hk[l];
      if (e.hys_) e.wall_dmax_[hk] = wb.dmax[l];
      e.wall_shear_[3 * hk] = wb.shx[l];
      e.wall_shear_[3 * hk + 1] = wb.shy[l];
      e.wall_shear_[3 * hk + 2] = wb.shz[l];
      e.fx[i] += wb.fx[l]; e.fy[i] += wb.fy[l]; e.fz[i] += wb.fz[l];
      e.tx[i] += wb.tx[l]; e.ty[i] += wb.ty[l]; e.tz[i] += wb.tz[l];
      Vec3& of = e.obj_force_[wb.obj[l]];
      of = of - Vec3{wb.fx[l], wb.fy[l], wb.fz[l]};
    }
    lanes = 0;
  }
  // A contact apart has no spring (written only when it had one).
  void clear_spring(std::size_t hk) {
    double* h = &e.wall_shear_[3 * hk];
    if (h[0] != 0.0 || h[1] != 0.0 || h[2] != 0.0) h[0] = h[1] = h[2] = 0.0;
    if (e.hys_ && e.wall_dmax_[hk] != 0.0) e.wall_dmax_[hk] = 0.0;
  }
  // Particle i against wall object obj; n points from the wall into the particle.
  void add(std::size_t i, std::size_t obj, Vec3 nv, double overlap, double r_eff, Vec3 wall_vel,
           const PairLaw& law, double cohesion_area_m2) {
    const std::size_t hk = obj * e.r.size() + i;
    if (overlap <= 0.0) return clear_spring(hk);
    const int l = lanes++;
    wb.hk[l] = hk;
    wb.obj[l] = obj;
    wb.i[l] = static_cast<int>(i);
    wb.nx[l] = nv.x; wb.ny[l] = nv.y; wb.nz[l] = nv.z;
    wb.ov[l] = overlap;
    wb.reff[l] = r_eff;
    wb.area[l] = cohesion_area_m2;
    wb.vx[l] = e.vx[i] - wall_vel.x; wb.vy[l] = e.vy[i] - wall_vel.y; wb.vz[l] = e.vz[i] - wall_vel.z;
    wb.wx[l] = e.wx[i]; wb.wy[l] = e.wy[i]; wb.wz[l] = e.wz[i];
    wb.r[l] = e.r[i];
    wb.m[l] = e.m[i];
    wb.inv_i[l] = e.inv_i[i];
    wb.shx[l] = e.wall_shear_[3 * hk];
    wb.shy[l] = e.wall_shear_[3 * hk + 1];
    wb.shz[l] = e.wall_shear_[3 * hk + 2];
    wb.es[l] = law.e_star_pa;
    wb.gs[l] = law.g_star_pa;
    wb.beta[l] = law.beta;
    wb.friction[l] = law.friction;
    wb.rolling[l] = law.rolling_friction;
    wb.coh[l] = law.cohesion_j_m3;
    wb.pull_off[l] = law.pull_off_n;
    if (e.hys_) {
      wb.k1_pre[l] = law.k1_pre;
      wb.k2_ratio[l] = law.k2_ratio;
      wb.zeta2[l] = 2.0 * law.zeta;
      wb.dmax[l] = e.wall_dmax_[hk];
    }
    if (lanes == WallBatch::kLanes) flush();
  }
};

void Engine::compute_forces() {
  // Each part adds to the force and torque sums in a fixed order: gravity, the contacts in
  // neighbour-list order, the bonds in bond order, the walls then the needles in (object,
  // particle) order.
  clear_forces();
  if (params_.engine == EngineKind::fast) {
    if (hys_) pair_forces<PairBatchF, true>();
    else pair_forces<PairBatchF, false>();
    bond_forces<BondBatchF>();
  } else {
    if (hys_) pair_forces<PairBatch, true>();
    else pair_forces<PairBatch, false>();
    bond_forces<BondBatch>();
  }
  obj_force_.assign(planes_.size() + capsules_.size(), Vec3{});
  WallGather walls(*this);
  plane_forces(walls);
  capsule_forces(walls);
  walls.flush();
}

// Gravity, and no torque.
void Engine::clear_forces() {
  const std::size_t n = r.size();
  double* __restrict pfx = fx.data();
  double* __restrict pfy = fy.data();
  double* __restrict pfz = fz.data();
  double* __restrict ptx = tx.data();
  double* __restrict pty = ty.data();
  double* __restrict ptz = tz.data();
  const double* __restrict w = weight_.data();
  for (std::size_t i = 0; i < n; ++i) {
    pfx[i] = 0.0;
    pfy[i] = 0.0;
    pfz[i] = -w[i];
    ptx[i] = pty[i] = ptz[i] = 0.0;
  }
}

// Particle-particle contacts: the list is walked once, clearing the pairs apart and
// gathering the touching ones into a batch; the batch's forces are computed lane by lane in
// a loop the compiler vectorises, then summed into the particles in list order, so the sums
// (and every bit of the result) are those of a pair-by-pair loop. Batch is PairBatch (the
// reference's double kernel) or PairBatchF (the fast engine's float kernel, whose inputs are
// rounded to float only after the gather has formed them in double).
template <class Batch, bool Hys>
void Engine::pair_forces() {
  using Real = typename Batch::Real;
  constexpr bool kFloat = std::is_same_v<Real, float>;
  const std::size_t n = r.size();
  // Local views: the stores into the force sums cannot alias the state, so the compiler keeps
  // the data pointers and i's values in registers instead of reloading them every pair.
  const double* __restrict px = x.data();
  const double* __restrict py = y.data();
  const double* __restrict pz = z.data();
  const double* __restrict pvx = vx.data();
  const double* __restrict pvy = vy.data();
  const double* __restrict pvz = vz.data();
  const double* __restrict pwx = wx.data();
  const double* __restrict pwy = wy.data();
  const double* __restrict pwz = wz.data();
  const double* __restrict pr = r.data();
  const double* __restrict pinv_i = inv_i.data();
  double* __restrict pfx = fx.data();
  double* __restrict pfy = fy.data();
  double* __restrict pfz = fz.data();
  double* __restrict ptx = tx.data();
  double* __restrict pty = ty.data();
  double* __restrict ptz = tz.data();
  PairLawConsts law;
  law.coh = pp_.cohesion_j_m3 * cohesion_scale_;
  law.es = pp_.e_star_pa;
  law.gs = pp_.g_star_pa;
  law.damp_t_over_n = std::sqrt(4.0 * law.gs / law.es);
  law.friction = pp_.friction;
  law.rolling = pp_.rolling_friction;
  law.dt = dt_;
  law.k1_pre = pp_.k1_pre;
  law.k2_ratio = pp_.k2_ratio;
  law.plastic = 1.0 - 1.0 / pp_.k2_ratio;
  // 2 zeta sqrt(m*) from the per-pair prefactor -2 sqrt(5/6) beta sqrt(2 E* m*).
  law.zeta_damp = 2.0 * pp_.zeta / (-kDampPre * pp_.beta * std::sqrt(2.0 * pp_.e_star_pa));
  double* __restrict pdmax = dmax_.data();
  const std::size_t* __restrict off = nb_off_.data();
  const int* __restrict nbj = nb_j_.data();
  const double* __restrict preff = pair_reff_.data();
  const double* __restrict pdamp = pair_damp_.data();
  double* __restrict psh = shear_.data();
  double* __restrict pfn = pair_fn_.data();
  double* __restrict pov = pair_ov_.data();
  Batch bt;  // ~19 kB (double) on the stack, filled before it is read
  int lanes = 0;
  auto flush = [&] {
    if constexpr (kFloat) {
      if constexpr (Hys) pair_kernel_f_hys(bt, lanes, law);
      else pair_kernel_f(bt, lanes, law);
    } else {
      if constexpr (Hys) pair_kernel_hys(bt, lanes, law);
      else pair_kernel(bt, lanes, law);
    }
    for (int l = 0; l < lanes; ++l) {
      const std::size_t k = bt.k[l];
      const auto i = static_cast<std::size_t>(bt.i[l]), j = static_cast<std::size_t>(bt.j[l]);
      if constexpr (Hys) pdmax[k] = bt.dmax[l];
      pfn[k] = bt.fn[l];
      pov[k] = bt.ov[l];
      psh[3 * k] = bt.shx[l];
      psh[3 * k + 1] = bt.shy[l];
      psh[3 * k + 2] = bt.shz[l];
      const double ffx = bt.fx[l], ffy = bt.fy[l], ffz = bt.fz[l];
      pfx[i] += ffx; pfy[i] += ffy; pfz[i] += ffz;
      pfx[j] -= ffx; pfy[j] -= ffy; pfz[j] -= ffz;
      ptx[i] += bt.tix[l]; pty[i] += bt.tiy[l]; ptz[i] += bt.tiz[l];
      ptx[j] += bt.tjx[l]; pty[j] += bt.tjy[l]; ptz[j] += bt.tjz[l];
    }
    lanes = 0;
  };
  const auto put = [](double v) { return static_cast<Real>(v); };
  for (std::size_t i = 0; i < n; ++i) {
    const double xi = px[i], yi = py[i], zi = pz[i], ri = pr[i];
    for (std::size_t k = off[i]; k < off[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(nbj[k]);
      const double dx = xi - px[j], dy = yi - py[j], dz = zi - pz[j];
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rj = pr[j];
      const double rs = ri + rj;
      const double gap2 = rs * rs - d2;  // the float kernel's overlap input
      if (kFloat ? !(gap2 > 0.0) : d2 >= rs * rs) {
        psh[3 * k] = psh[3 * k + 1] = psh[3 * k + 2] = 0.0;
        pfn[k] = 0.0;
        pov[k] = 0.0;
        if constexpr (Hys) pdmax[k] = 0.0;
        continue;
      }
      const int l = lanes++;
      bt.k[l] = k;
      bt.i[l] = static_cast<int>(i);
      bt.j[l] = static_cast<int>(j);
      bt.dx[l] = put(dx); bt.dy[l] = put(dy); bt.dz[l] = put(dz); bt.d2[l] = put(d2);
      if constexpr (kFloat) bt.gap2[l] = put(gap2);
      bt.ri[l] = put(ri); bt.rj[l] = put(rj);
      bt.vx[l] = put(pvx[i] - pvx[j]); bt.vy[l] = put(pvy[i] - pvy[j]); bt.vz[l] = put(pvz[i] - pvz[j]);
      bt.wsx[l] = put(ri * pwx[i] + rj * pwx[j]);
      bt.wsy[l] = put(ri * pwy[i] + rj * pwy[j]);
      bt.wsz[l] = put(ri * pwz[i] + rj * pwz[j]);
      bt.wrx[l] = put(pwx[i] - pwx[j]); bt.wry[l] = put(pwy[i] - pwy[j]); bt.wrz[l] = put(pwz[i] - pwz[j]);
      bt.shx[l] = put(psh[3 * k]); bt.shy[l] = put(psh[3 * k + 1]); bt.shz[l] = put(psh[3 * k + 2]);
      bt.reff[l] = put(preff[k]);
      bt.damp[l] = put(pdamp[k]);
      bt.ieff[l] = put(1.0 / (pinv_i[i] + pinv_i[j]));
      if constexpr (Hys) bt.dmax[l] = put(pdmax[k]);
      if (lanes == Batch::kLanes) flush();
    }
  }
  if (lanes > 0) flush();
}

// Bonds: normal and shear springs with damping; break on tensile or shear stress. Batched
// like the contacts: gathered in bond order, computed by bond_kernel() (BondBatch) or
// bond_kernel_f() (BondBatchF), applied in order.
template <class Batch>
void Engine::bond_forces() {
  using Real = typename Batch::Real;
  constexpr bool kFloat = std::is_same_v<Real, float>;
  const double* __restrict px = x.data();
  const double* __restrict py = y.data();
  const double* __restrict pz = z.data();
  const double* __restrict pvx = vx.data();
  const double* __restrict pvy = vy.data();
  const double* __restrict pvz = vz.data();
  const double* __restrict pwx = wx.data();
  const double* __restrict pwy = wy.data();
  const double* __restrict pwz = wz.data();
  const double* __restrict pr = r.data();
  double* __restrict pfx = fx.data();
  double* __restrict pfy = fy.data();
  double* __restrict pfz = fz.data();
  double* __restrict ptx = tx.data();
  double* __restrict pty = ty.data();
  double* __restrict ptz = tz.data();
  // Blocks of consecutive bonds: the kernel reads the bonds' constants in place; a dead bond
  // is computed with the rest and its result dropped.
  Batch bb;  // filled before it is read
  double* __restrict pb_us = b_us_.data();
  const double* __restrict plen0 = b_len0_.data();
  const auto put = [](double v) { return static_cast<Real>(v); };
  const std::size_t nbonds = b_i_.size();
  for (std::size_t b0 = 0; b0 < nbonds; b0 += Batch::kLanes) {
    const int count = static_cast<int>(std::min<std::size_t>(Batch::kLanes, nbonds - b0));
    for (int l = 0; l < count; ++l) {
      const std::size_t b = b0 + static_cast<std::size_t>(l);
      const auto i = static_cast<std::size_t>(b_i_[b]), j = static_cast<std::size_t>(b_j_[b]);
      const double ri = pr[i], rj = pr[j];
      const double dx = px[i] - px[j], dy = py[i] - py[j], dz = pz[i] - pz[j];
      bb.dx[l] = put(dx); bb.dy[l] = put(dy); bb.dz[l] = put(dz);
      // The float kernel's stretch input, formed in double (no float cancellation).
      if constexpr (kFloat) bb.dd[l] = put(dx * dx + dy * dy + dz * dz - plen0[b] * plen0[b]);
      bb.wsx[l] = put(ri * pwx[i] + rj * pwx[j]);
      bb.wsy[l] = put(ri * pwy[i] + rj * pwy[j]);
      bb.wsz[l] = put(ri * pwz[i] + rj * pwz[j]);
      bb.vx[l] = put(pvx[i] - pvx[j]); bb.vy[l] = put(pvy[i] - pvy[j]); bb.vz[l] = put(pvz[i] - pvz[j]);
      bb.usx[l] = put(pb_us[3 * b]); bb.usy[l] = put(pb_us[3 * b + 1]); bb.usz[l] = put(pb_us[3 * b + 2]);
    }
    const BondConsts bc{b_len0_.data() + b0, b_kn_.data() + b0, b_ks_.data() + b0,
                        b_gn_.data() + b0, b_gs_.data() + b0, b_area_.data() + b0,
                        b_sig_.data() + b0, b_tau_.data() + b0, b_fn_safe_.data() + b0,
                        b_fs2_safe_.data() + b0};
    if constexpr (kFloat) bond_kernel_f(bb, bc, count, dt_);
    else bond_kernel(bb, bc, count, dt_);
    for (int l = 0; l < count; ++l) {
      const std::size_t b = b0 + static_cast<std::size_t>(l);
      if (!b_alive_[b]) continue;
      if (bb.broken[l]) {
        b_alive_[b] = 0;
        ++bonds_broken_;
        continue;
      }
      const auto i = static_cast<std::size_t>(b_i_[b]), j = static_cast<std::size_t>(b_j_[b]);
      pb_us[3 * b] = bb.usx[l];
      pb_us[3 * b + 1] = bb.usy[l];
      pb_us[3 * b + 2] = bb.usz[l];
      const double ffx = bb.fx[l], ffy = bb.fy[l], ffz = bb.fz[l];
      pfx[i] += ffx; pfy[i] += ffy; pfz[i] += ffz;
      pfx[j] -= ffx; pfy[j] -= ffy; pfz[j] -= ffz;
      const double ri = pr[i], rj = pr[j];
      const double ccx = bb.cx[l], ccy = bb.cy[l], ccz = bb.cz[l];
      ptx[i] -= ri * ccx; pty[i] -= ri * ccy; ptz[i] -= ri * ccz;
      ptx[j] -= rj * ccx; pty[j] -= rj * ccy; ptz[j] -= rj * ccz;
    }
  }
}

void Engine::plane_forces(WallGather& g) {
  const std::size_t n = r.size();
  if (plane_lists_.size() != planes_.size()) plane_lists_.assign(planes_.size(), PlaneList{});
  for (std::size_t p = 0; p < planes_.size(); ++p) {
    const Plane& pl = planes_[p];
    if (!pl.active) continue;
    auto touch = [&](std::size_t i) {
      const double dist = pl.n.x * x[i] + pl.n.y * y[i] + pl.n.z * z[i] - pl.offset_m;
      const double ov = r[i] - dist;
      if (ov <= 0.0) {
        g.clear_spring(p * n + i);
        return ov;
      }
      const double area = kPi * (r[i] * r[i] - dist * dist);
      g.add(i, p, pl.n, ov, r[i], pl.vel_m_s, pc_, area);
      return ov;
    };
    PlaneList& list = plane_lists_[p];
    const bool same_plane = list.n.x == pl.n.x && list.n.y == pl.n.y && list.n.z == pl.n.z &&
                            list.offset_m == pl.offset_m;
    if (list.valid && list.build == builds_ && same_plane && drift_m_ <= kListDrift * skin_) {
      // Only the particles that can reach the plane; the rest are apart with zero springs.
      for (const int i : list.near) touch(static_cast<std::size_t>(i));
      continue;
    }
    // Every particle, as a list for the next steps: one not near now stays apart while the
    // plane holds still and no particle has drifted more than kListDrift skins since the
    // build (a component of n.(x_t - x_now) is at most |n|_1 (drift_m_ + kListDrift skin)).
    // The slack covers rounding in dist, far below the skin.
    const bool collect = drift_m_ <= kListDrift * skin_;
    const double n1 = std::fabs(pl.n.x) + std::fabs(pl.n.y) + std::fabs(pl.n.z);
    const double reach = n1 * (drift_m_ + kListDrift * skin_);
    list.near.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const double ov = touch(i);
      const double slack = 1e-12 * (n1 * (std::fabs(x[i]) + std::fabs(y[i]) + std::fabs(z[i])) +
                                    std::fabs(pl.offset_m) + r[i] + reach);
      if (collect && !(ov + reach + slack <= 0.0)) list.near.push_back(static_cast<int>(i));
    }
    list.valid = collect;
    list.build = builds_;
    list.n = pl.n;
    list.offset_m = pl.offset_m;
  }
}

void Engine::capsule_forces(WallGather& g) {
  const std::size_t n = r.size();
  if (capsule_lists_.size() != capsules_.size())
    capsule_lists_.assign(capsules_.size(), CapsuleList{});
  for (std::size_t c = 0; c < capsules_.size(); ++c) {
    const Capsule& cp = capsules_[c];
    const std::size_t obj = planes_.size() + c;
    const Vec3 ab = cp.b - cp.a;
    const double l2 = dot(ab, ab);
    auto touch = [&](std::size_t i) {
      const Vec3 p{x[i], y[i], z[i]};
      const double t = l2 > 0 ? std::clamp(dot(p - cp.a, ab) / l2, 0.0, 1.0) : 0.0;
      const Vec3 dvec = p - (cp.a + t * ab);
      const double dist = std::sqrt(dot(dvec, dvec));
      double ov = cp.radius_m + r[i] - dist;
      Vec3 nv{};
      if (ov > 0 && dist > 0) nv = (1.0 / dist) * dvec;
      else ov = -1.0;
      const double reff = r[i] * cp.radius_m / (r[i] + cp.radius_m);
      const double dp = dist - cp.radius_m;  // centre to needle surface
      const double area = ov > 0 ? kPi * std::max(r[i] * r[i] - dp * dp, 0.0) : 0.0;
      g.add(i, obj, nv, ov, reff, cp.vel_m_s, pn_, area);
    };
    // A particle outside the capsule's box grown by the largest particle cannot touch it.
    CapsuleList& list = capsule_lists_[c];
    const double moved =
        std::max({std::fabs(cp.a.x - list.a.x), std::fabs(cp.a.y - list.a.y),
                  std::fabs(cp.a.z - list.a.z), std::fabs(cp.b.x - list.b.x),
                  std::fabs(cp.b.y - list.b.y), std::fabs(cp.b.z - list.b.z)});
    if (cp.active && list.valid && list.build == builds_ && list.radius_m == cp.radius_m &&
        drift_m_ <= kListDrift * skin_ && moved <= kListDrift * skin_) {
      // Only the particles that were in the box grown by the slack; the rest are still out.
      for (const int i : list.near) touch(static_cast<std::size_t>(i));
      continue;
    }
    // Every particle, and the list for the next steps: a particle outside the box grown by
    // the drift now plus kListDrift skins for the particles and as much for the capsule
    // stays outside the box while both hold (each moves at most that far on an axis); the
    // slack covers rounding, far below the skin.
    const double grow = cp.radius_m + r_max_;
    const double bx0 = std::min(cp.a.x, cp.b.x) - grow, bx1 = std::max(cp.a.x, cp.b.x) + grow;
    const double by0 = std::min(cp.a.y, cp.b.y) - grow, by1 = std::max(cp.a.y, cp.b.y) + grow;
    const double bz0 = std::min(cp.a.z, cp.b.z) - grow, bz1 = std::max(cp.a.z, cp.b.z) + grow;
    const bool collect = cp.active && drift_m_ <= kListDrift * skin_;
    const double slack = 1e-12 * (std::max({std::fabs(bx0), std::fabs(bx1), std::fabs(by0),
                                            std::fabs(by1), std::fabs(bz0), std::fabs(bz1)}) +
                                  grow);
    const double margin = drift_m_ + 2.0 * kListDrift * skin_ + slack;
    list.near.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const double xi = x[i], yi = y[i], zi = z[i];
      if (collect && !(xi < bx0 - margin || xi > bx1 + margin || yi < by0 - margin ||
                       yi > by1 + margin || zi < bz0 - margin || zi > bz1 + margin))
        list.near.push_back(static_cast<int>(i));
      if (!cp.active || xi < bx0 || xi > bx1 || yi < by0 || yi > by1 || zi < bz0 || zi > bz1)
        g.clear_spring(obj * n + i);
      else
        touch(i);
    }
    list.valid = collect;
    list.build = builds_;
    list.a = cp.a;
    list.b = cp.b;
    list.radius_m = cp.radius_m;
  }
}

void Engine::step() {
  const std::size_t n = r.size();
  if (!primed_) {
    if (needs_rebuild()) build_neighbours();
    if (wall_shear_.size() != 3 * n * (planes_.size() + capsules_.size())) reset_wall_history();
    if (preset_plastic_) preset_plastic_history();
    compute_forces();
    primed_ = true;
  }
  const double h = 0.5 * dt_;
  // Kick, drift, and the displacement range needs_rebuild() would take, in one pass.
  const bool listed = have_list();
  double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h * inv_m[i], b = h * inv_i[i];
    vx[i] += a * fx[i]; vy[i] += a * fy[i]; vz[i] += a * fz[i];
    wx[i] += b * tx[i]; wy[i] += b * ty[i]; wz[i] += b * tz[i];
    x[i] += dt_ * vx[i]; y[i] += dt_ * vy[i]; z[i] += dt_ * vz[i];
    if (listed) {
      const double d[3] = {x[i] - x0_[i], y[i] - y0_[i], z[i] - z0_[i]};
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], d[c]);
        hi[c] = std::max(hi[c], d[c]);
      }
    }
  }
  if (!listed || moved_past_skin(lo, hi)) build_neighbours();
  else note_drift(lo, hi);
  compute_forces();
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h * inv_m[i], b = h * inv_i[i];
    vx[i] += a * fx[i]; vy[i] += a * fy[i]; vz[i] += a * fz[i];
    wx[i] += b * tx[i]; wy[i] += b * ty[i]; wz[i] += b * tz[i];
  }
  time_ += dt_;
  ++steps_;
}

double Engine::kinetic_energy_j() const {
  double e = 0.0;
  for (std::size_t i = 0; i < r.size(); ++i)
    e += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]) +
         0.5 / inv_i[i] * (wx[i] * wx[i] + wy[i] * wy[i] + wz[i] * wz[i]);
  return e;
}

void Engine::preset_plastic_history() {
  preset_plastic_ = false;
  // delta_p = delta_max (1 - k1/k2) = delta: delta_max = delta / (1 - 1/k2_ratio).
  auto dmax_for = [](double ov, const PairLaw& law) {
    return law.k2_ratio > 1.0 ? ov / (1.0 - 1.0 / law.k2_ratio) : ov;
  };
  const std::size_t n = r.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = nb_off_[i]; k < nb_off_[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(nb_j_[k]);
      const double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
      const double ov = r[i] + r[j] - std::sqrt(dx * dx + dy * dy + dz * dz);
      if (ov > 0.0) dmax_[k] = dmax_for(ov, pp_);
    }
  for (std::size_t p = 0; p < planes_.size(); ++p) {
    const Plane& pl = planes_[p];
    if (!pl.active) continue;
    for (std::size_t i = 0; i < n; ++i) {
      const double ov = r[i] - (pl.n.x * x[i] + pl.n.y * y[i] + pl.n.z * z[i] - pl.offset_m);
      if (ov > 0.0) wall_dmax_[p * n + i] = dmax_for(ov, pc_);
    }
  }
}

double Engine::max_speed_m_s() const {
  double v2 = 0.0;
  for (std::size_t i = 0; i < r.size(); ++i)
    v2 = std::max(v2, vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
  return std::sqrt(v2);
}

double Engine::pair_max_overlap_m(int i, int j) const {
  if (!hys_ || i == j || nb_off_.size() != r.size() + 1) return 0.0;
  const auto a = static_cast<std::size_t>(std::min(i, j));
  const int b = std::max(i, j);
  for (std::size_t k = nb_off_[a]; k < nb_off_[a + 1]; ++k)
    if (nb_j_[k] == b) return k < dmax_.size() ? dmax_[k] : 0.0;
  return 0.0;
}

std::size_t Engine::contact_count() const {
  std::size_t c = 0;
  for (double o : pair_ov_) c += o > 0 ? 1 : 0;
  return c;
}

void Engine::collect_contacts(std::vector<double>& force_n, std::vector<double>& overlap_m) const {
  for (std::size_t k = 0; k < pair_ov_.size(); ++k) {
    if (pair_ov_[k] <= 0) continue;
    force_n.push_back(std::fabs(pair_fn_[k]));
    overlap_m.push_back(pair_ov_[k]);
  }
}

void Engine::touching_pairs(std::vector<std::pair<int, int>>& out) const {
  for (std::size_t i = 0; i + 1 < nb_off_.size(); ++i)
    for (std::size_t k = nb_off_[i]; k < nb_off_[i + 1]; ++k)
      if (pair_ov_[k] > 0) out.emplace_back(static_cast<int>(i), nb_j_[k]);
}

std::size_t Engine::bytes_allocated() const {
  std::size_t b = 0;
  for (const auto* v : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                        &r, &m, &weight_, &inv_m, &inv_i, &shear_, &shear_old_, &dmax_, &dmax_old_, &wall_dmax_, &pair_fn_, &pair_ov_, &pair_reff_, &pair_damp_, &x0_,
                        &y0_, &z0_, &bin_xyzr_, &wall_shear_, &b_kn_, &b_ks_, &b_gn_, &b_gs_, &b_area_,
                        &b_len0_, &b_sig_, &b_tau_, &b_fn_safe_, &b_fs2_safe_, &b_us_})
    b += v->capacity() * sizeof(double);
  for (const auto* v : {&nb_j_, &nb_j_old_, &bin_of_, &bin_start_, &bin_order_, &tmp_, &b_i_,
                        &b_j_, &b_zone_})
    b += v->capacity() * sizeof(int);
  b += (nb_off_.capacity() + nb_off_old_.capacity()) * sizeof(std::size_t);
  b += b_alive_.capacity();
  return b;
}

}  // namespace rowfeed::plant::dem
