#pragma once
/// \file Parameters of the reduced DEM plug model: materials (HU et al. 2022 Table 6), contact
/// laws (LIGGGHTS-comparable hertz + history + sjkr + cdt), root bonds, filling, outcome
/// thresholds. Lengths in the public structs are mm unless the name says otherwise.
#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rowfeed::plant::dem {

/// An elastic material.
struct Material {
  double shear_modulus_pa = 1.597e6;  ///< G
  double poisson = 0.246;             ///< nu
  double density_kg_m3 = 793.85;      ///< rho
  double youngs_pa() const { return 2.0 * shear_modulus_pa * (1.0 + poisson); }
};

/// Coefficients of one contact pair type.
struct PairCoefficients {
  double restitution = 0.2;
  double friction = 0.65;          ///< static (Coulomb) friction
  double rolling_friction = 0.05;  ///< CDT mu_r (not in Table 6; LIGGGHTS peer value)
  double cohesion_j_m3 = 0.0;      ///< SJKR cohesion energy density k: F = k * contact area
  double pull_off_n = 0.0;         ///< constant adhesive force while touching (EEPA's f0 form), N
};

/// The cell of one tray type: an inverted square frustum, open at the top.
struct CellGeometry {
  double top_mm = 42.0;     ///< opening, square side (HU et al. 2022 §2: 41.89-42.14)
  double bottom_mm = 18.5;  ///< floor, square side (HU et al. 2022 §2: 18.16-18.92)
  double depth_mm = 44.0;   ///< (HU et al. 2022 §2: 43.27-44.65)
  /// 72: HU et al. 2022; 105/128: own numbers from TIAN et al. 2023's pitch (37/32 mm) and 40 mm tray.
  static CellGeometry for_tray(int cells);
  double volume_mm3() const;
};

/// Which force kernels a pick runs (`DemParams::engine`, JSON "engine": "reference" | "fast").
/// reference: the double-precision path of sessions 1-5, every bit as it was (kept as the
/// yardstick of `rowfeed dem --validate`). fast: the same laws with single-precision pair and
/// bond kernels (positions, velocities and force sums stay double); not bit-identical to the
/// reference, agreeing with it within its seed-to-seed error (docs/dem.md, Validation harness).
/// Either is bit-reproducible for a seed on any thread count. Filling always runs the
/// reference (a packing is shared by both).
enum class EngineKind { reference, fast };
const char* engine_name(EngineKind k);

/// The normal contact law of particle-particle, particle-needle and particle-cell contacts
/// (`DemParams::contact_law`, JSON "contact_law": "hertz" | "hysteretic").
/// hertz: LIGGGHTS `hertz` (elastic, restitution by a dashpot), every bit as before.
/// hysteretic: Walton-Braun (1986) elasto-plastic linear springs: loading k1 while the overlap
/// grows past the largest it has reached (delta_max), unloading and reloading k2 >= k1 about
/// the permanent overlap delta_p = delta_max (1 - k1/k2); the spring never pulls (adhesion
/// stays the SJKR and pull-off terms). The tangential spring, friction, rolling and cohesion
/// are those of hertz. delta_max is per-pair history, kept with the tangential spring.
enum class ContactLaw { hertz, hysteretic };
const char* contact_law_name(ContactLaw k);

/// Constants of the hysteretic law (ContactLaw::hysteretic).
struct HystereticLaw {
  /// k1 = k1_factor * E* * R* (N/m): the loading stiffness per pair, with E* and R* of the pair
  /// (so it scales with particle size like a linear spring of a continuum of modulus ~E*).
  double k1_factor = 0.5;
  /// k2 / k1 of each pair type; 0 = 1/e^2 from that pair's restitution (Table 6), the
  /// Walton-Braun result e = sqrt(k1/k2) for a head-on impact.
  double k2_over_k1 = 0.0;
  /// Viscous normal damping while the spring pushes, as a fraction of critical for k2
  /// (0 = the hysteresis alone dissipates).
  double damping_ratio = 0.0;
  /// The step: at most this fraction of pi sqrt(m*/k2), the duration of an elastic impact on the
  /// stiff branch, for the smallest particle against a particle, the cell and a needle (and never
  /// more than the Rayleigh-based step).
  double dt_fraction_of_contact = 0.1;
};

/// Everything the DEM needs besides geometry, packing and seedling. Defaults: HU et al. 2022
/// Table 6 for materials and coefficients, LIGGGHTS peer deck for what Table 6 lacks.
struct DemParams {
  Material particle{};                                    // HU et al. 2022 Table 6 (plug particle)
  Material needle{7.9e10, 0.269, 7890.0};                 // HU et al. 2022 Table 6 (45 steel)
  Material cell{1.25e9, 0.35, 1050.0};                    // HU et al. 2022 Table 6 (polystyrene)
  PairCoefficients particle_particle{0.2, 0.65, 0.05, 2.0e4};  // Table 6; k: peer deck
  PairCoefficients particle_needle{0.6, 0.397, 0.05, 0.0};     // Table 6
  PairCoefficients particle_cell{0.4, 0.441, 0.05, 0.0};       // Table 6; k: calibration knob
  double gravity_m_s2 = 9.81;

  // Resolution ("reduced" plug): radii uniform in [r_min, radius_ratio * r_min], r_min chosen
  // so that the settled cell holds about `target_particles`.
  int target_particles = 1200;
  double radius_ratio = 2.0;          ///< r_max / r_min (peer deck: 1.0 / 0.5 mm)
  double radius_min_mm = 0.0;         ///< > 0: use this instead of deriving it from the count
  double expected_solid_fraction = 0.53;  ///< for deriving r_min (peer packing: 0.531)

  EngineKind engine = EngineKind::reference;  ///< force kernels of a pick (see EngineKind)
  ContactLaw contact_law = ContactLaw::hertz;  ///< normal law of the pick (filling: always hertz)
  HystereticLaw hysteretic{};
  double dt_fraction_of_rayleigh = 0.2;  ///< dt = this * Rayleigh time of the smallest particle
  double dt_s = 0.0;                      ///< > 0: fixed time step instead
  double skin_mm = 0.0;                   ///< Verlet skin; 0 = 0.4 * r_min (peer: 0.2 mm at 0.5 mm)
  /// Density scaling of the particles' inertia only (their weight stays rho g V): the
  /// quasi-static speed-up of DEM practice, dt grows with its square root. 1 = physical.
  double inertia_scale = 1.0;
  /// Scaling of the particles' moment of inertia only (on top of inertia_scale; the
  /// translation and the weight keep the physical mass). The fastest modes of the plug are
  /// spins driven by the tangential springs: k_t / k_n = 6 G* / E* = 1.29 (Table 6's nu) acting
  /// at the lever r on I = 0.4 m r^2 gives omega_spin^2 = 2.5 * 1.29 = 3.2 x the normal mode's,
  /// so at 0.2 T_R they were under-resolved and heated the packing (grip force half the
  /// converged value). 3 brings them to the normal modes' speed; results then equal those at
  /// 0.1 T_R with physical inertia (docs/dem.md, time step). 1 = physical (0.4 m r^2).
  double rotational_inertia_scale = 3.0;
  /// Filling's own step (cached, so it need not be fast): a pick's dt can change on the
  /// same packing.
  double fill_dt_fraction_of_rayleigh = 0.2;

  // Filling (settle under gravity, strike off at the rim, rest).
  double fill_fall_s = 0.16;
  double fill_rest_s = 0.06;
  double fill_overfill = 1.45;  ///< particles poured / particles expected in the cell

  // Root binding: parallel-bond-like springs between near neighbours (no bending moment).
  double bond_gap_factor = 0.15;        ///< bond pairs with gap < this * (ri + rj)
  double bond_probability = 0.85;       ///< in the densest root zone; others scaled by the zone map
  double bond_radius_factor = 0.8;      ///< bond radius / min(ri, rj)
  double bond_modulus_pa = 1.0e6;       ///< normal stiffness per area times length (kn = E A / L)
  double bond_shear_ratio = 0.4;        ///< ks / kn
  // Calibrated (docs/dem.md): about 9x the plug cohesion 21.7 kPa of HU et al. 2022 §2, because a
  // bond carries a neighbourhood of the cross-section through its small area; chosen so that
  // the machine's own deep, converging grip (TIAN et al. 2023's claw) does not tear whole plugs.
  double bond_tensile_pa = 200e3;      ///< nominal tensile strength
  double bond_shear_pa = 200e3;
  double bond_damping_ratio = 0.3;      ///< of critical, against undamped bond ringing
  /// Roots stuck to the cell wall as SJKR k (J/m^3) particle-cell during the pick only (not
  /// while filling), times root binding. Off by default: its pull grows with the overlap, so
  /// it sucks particles into the wall (equilibrium overlap ~0.17 mm at 3e5) and the pull-out
  /// becomes a steep, non-monotone function of it (docs/dem.md).
  double wall_adhesion_j_m3 = 0.0;
  /// The substrate's and roots' adhesion to the cell wall as a constant pull-off per
  /// particle-cell contact (EEPA's f0 form), N, during the pick only, at root binding 1: the
  /// effective pull-off is wall_pull_off_effective_n(). Calibrated: nominal pull-out ~2.3 N on
  /// the path of HU et al. 2022 (whose plugs pulled out at up to 2.443 N).
  double wall_pull_off_n = 0.1;
  /// The part of wall_pull_off_n that does not scale with the roots (substrate sticks to
  /// polystyrene whether or not roots reach the wall), f in [0, 1]: effective pull-off =
  /// wall_pull_off_n * (f + (1 - f) * root_binding). 0 = all of it scales with the root binding
  /// (sessions 1-11). A nominal plug (root binding 1) gets wall_pull_off_n whatever f.
  double wall_pull_off_root_free_fraction = 0.0;

  // Moisture: SJKR k follows moisture as 1 - ((m - m_opt)/m_span)^2, floored (assumed law).
  double moisture_optimum_pct = 45.0;
  double moisture_span_pct = 40.0;
  double moisture_floor = 0.25;

  // Drop over the cup (TIAN et al. 2023 step 7): after the lift the needles withdraw along the
  // claw's path in reverse in drop_open_s (STEP blend) while the finger base holds the plug.
  double drop_open_s = 0.1;   ///< rod retraction over the inserted length (assumed); 0 = no drop phase
  double drop_max_s = 0.15;   ///< a plug still on the needles after this is stuck
  /// A path that ends with the plug's bottom still in the cell (the machine's ends as the
  /// tips leave the tray top) is lifted on until the bottom is this far above the rim; 0 = off.
  double lift_clearance_mm = 3.0;
  /// The needles start clear of every particle: when a needle at the path's first pose would
  /// come nearer than this to the plug's highest particle top (the surface is rough: a few
  /// particles stand up to ~0.6 mm above top_mm, its 98th percentile), the pick begins with an
  /// approach from straight above, tips this far above that top (run_pick); 0 = off (start at
  /// the path's first pose, inside whatever stands there).
  double approach_clearance_mm = 0.1;

  // Outcome.
  /// Mass lost above this -> broken (S2). Inside the gap of the bimodal mass lost of 70 machine
  /// picks (0.07-0.17 whole, 0.28-0.36 torn; docs/dem.md), so chaotic scatter does not flip it.
  double broken_mass_fraction = 0.22;
  double lifted_mass_fraction = 0.5;    ///< main cluster above the rim at least this -> lifted
  double needle_offset_y_mm = 6.0;      ///< each finger's two needles at +-this along y
  double needle_length_mm = 60.0;

  /// r_min in mm (derived from target_particles unless radius_min_mm > 0).
  double r_min_mm(const CellGeometry& cell) const;
  double r_max_mm(const CellGeometry& cell) const { return radius_ratio * r_min_mm(cell); }
  /// SJKR k scale for a substrate moisture, 0..1.
  double moisture_factor(double moisture_pct) const;
  /// The wall pull-off per particle-cell contact of a plug of this root binding (negative
  /// binding counts as 0), N: wall_pull_off_n * (f + (1 - f) * root_binding), f =
  /// wall_pull_off_root_free_fraction. What a pick adds to particle_cell.pull_off_n.
  double wall_pull_off_effective_n(double root_binding) const;
};

/// Rayleigh time, s: pi r sqrt(rho/G) / (0.1631 nu + 0.8766) (as LIGGGHTS check/timestep/gran).
double rayleigh_time_s(double radius_m, const Material& m);

/// Read DemParams from JSON: every key optional, unknown keys refused (notes, keys starting
/// with '_', skipped). Throws ConfigError naming `where` (the file), the key and what was
/// expected.
DemParams dem_params_from_json(const nlohmann::json& j, const std::string& where = "dem params");

}  // namespace rowfeed::plant::dem
