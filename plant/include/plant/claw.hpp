#pragma once
/// \file Claw kinematics, pure functions.
/// TIAN et al. 2023: the push-rod needle claw (eq. 14 design system and the linkage vs stroke).
/// HU et al. 2022: the finger-clamping claw (eq. 1) and RecurDyn STEP motions (Table 3).
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rowfeed::plant {

/// TIAN et al. 2023 eq. (14): 2 Z sin(beta) + A = X, Y + H + N = Z, 2 H tan(beta) + L = X.
struct ClawDesign {
  double pivot_distance_mm = 28.0;  ///< X (TIAN et al. 2023 eq. 14)
  double closed_gap_mm = 2.0;       ///< A, tip gap when closed
  double stroke_mm = 50.0;          ///< Y, push-rod stroke
  double margin_mm = 4.0;           ///< N
  double plate_gap_mm = 35.0;       ///< H, chosen (TIAN et al. 2023 -> Z 89, beta 8.4, L 17.7)
  double needle_length_mm = 89.0;   ///< Z, pivot to tip
  double hole_distance_mm = 17.7;   ///< L, the fixed plate's holes
  double needle_diameter_mm = 2.0;  // TIAN et al. 2023
  static ClawDesign from_json(const nlohmann::json& j, const std::string& where);
};

struct ClawSolution {
  double needle_length_mm = 0.0;  ///< Z
  double plate_gap_mm = 0.0;      ///< H
  double hole_distance_mm = 0.0;  ///< L
  double beta_deg = 0.0;
};

/// Given X, A, Y, N and beta: Z = (X - A) / (2 sin beta), H = Z - Y - N, L = X - 2 H tan beta.
ClawSolution solve_claw_for_beta(double X_mm, double A_mm, double Y_mm, double N_mm, double beta_deg);
/// Given X, A, Y, N and H: Z = Y + H + N, beta = asin((X - A) / (2 Z)), L = X - 2 H tan beta.
ClawSolution solve_claw_for_plate_gap(double X_mm, double A_mm, double Y_mm, double N_mm, double H_mm);

/// The needle pair at one push-rod stroke.
struct NeedlePose {
  double tip_gap_mm = 0.0;          ///< distance between the two tips
  double tip_below_plate_mm = 0.0;  ///< tips below the fixed plate (+ = below)
  double beta_deg = 0.0;            ///< each needle from vertical
};

/// Linkage: pivot at h(r) = H + Y - r above the fixed plate, x = +/- X/2; needle through the
/// hole at +/- L/2; tan beta = (X - L) / (2 h); tip x = X/2 - Z sin beta; below = Z cos beta - h.
/// stroke_mm is clamped to [0, Y].
NeedlePose needle_pose(const ClawDesign& d, double stroke_mm);

/// The claw as the machine sees it (MachineState::claw).
struct ClawPose {
  double tip_gap_mm = 0.0;
  double beta_deg = 0.0;
  double tip_z_mm = 0.0;  ///< needle tips above the tray's top surface (negative = inside the cells)
  double tip_below_plate_mm = 0.0;
};

namespace hu2022 {

/// RecurDyn/ADAMS STEP(time, t0, h0, t1, h1): h0 + (h1 - h0) d^2 (3 - 2 d), d clamped to [0, 1].
double recurdyn_step(double time_s, double t0_s, double h0, double t1_s, double h1);

/// Finger-clamping claw structure, HU et al. 2022 Table 2.
struct FingerClaw {
  double L1_mm = 34.0, L2_mm = 30.0, L3_mm = 158.5, L4_mm = 55.5;
  double H1_mm = 25.5, H2_mm = 92.5, H1_closed_mm = 42.5;
  double alpha_closed_deg = 11.0;
};

/// HU et al. 2022 eq. (1) evaluated with Table 2: tan a = (L1 - L2) / (2 H2),
/// tan a' = (L1 - L2) / (2 H2'), 2 (L3 - L4) sin a + L2 = L1, 2 (L3 - L4') sin a' + L2 = L1,
/// L4' cos a' = L4 cos a + H2 - H2', D = L3 cos a - H2 + H1. Table 2's values are rounded
/// to 0.1 mm and over-determine the system, so the two unused equations leave residuals.
struct FingerClawEq1 {
  double alpha_open_deg = 0.0;     ///< from tan a = (L1 - L2) / (2 H2)
  double H2_closed_mm = 0.0;       ///< from tan a'
  double L4_closed_mm = 0.0;       ///< from 2 (L3 - L4') sin a' + L2 = L1
  double D_open_mm = 0.0;          ///< push-ring bracket above the tray top, open
  double residual_eq1_mm = 0.0;    ///< 2 (L3 - L4) sin a + L2 - L1 with Table 2's L4
  double residual_eq3_mm = 0.0;    ///< L4' cos a' - (L4 cos a + H2 - H2')
};
FingerClawEq1 evaluate_eq1(const FingerClaw& c);

/// RecurDyn tip distance, HU et al. 2022 §2.2: 23.91 mm fully open, 7.15 mm fully closed.
inline constexpr double kFingerTipOpenMm = 23.91;
inline constexpr double kFingerTipClosedMm = 7.15;
/// Tip distance at a clamp-cylinder stroke (0 .. 50 mm), linear between the paper's two
/// RecurDyn end values (assumption: the paper gives only the curve, Fig. 8).
double finger_tip_distance_mm(double clamp_stroke_mm, double full_stroke_mm = 50.0);

/// One row of HU et al. 2022 Table 3 (insertion depth 27..36 mm).
struct Table3Row {
  int depth_mm = 34;        ///< insertion depth into the plug
  double stroke_mm = 54.0;  ///< longitudinal stroke = depth + 20 mm start height
  double ramp_s = 0.193;    ///< STEP duration down (and up)
  double clamp_start_s = 0.096;  ///< clamp STEP(time, t_c, 0, t_c + 0.2, 50)
};
/// Throws ConfigError outside 27..36.
Table3Row table3(int depth_mm);
/// Longitudinal displacement (mm, - = down): STEP(t,0,0,ramp,-s) + STEP(t,T,-s,T+ramp,0),
/// the second STEP counted from its start value (-s before T), so the claw goes down, holds
/// at -s until T and comes back to 0 (a literal sum would read -2 s during the hold).
double insertion_mm(const Table3Row& row, double time_s, double hold_until_s);
/// HU et al. 2022 Table 3, 34 mm: STEP(t,0,0,0.193,-54) + STEP(t,T,-54,T+0.193,0).
double insertion_34mm(double time_s, double hold_until_s);
/// Clamp-cylinder displacement STEP(t, t_c, 0, t_c + 0.2, 50), mm.
double clamp_mm(const Table3Row& row, double time_s);
/// HU et al. 2022 Table 3, 34 mm: STEP(t,0.096,0,0.296,50), mm.
double clamp_displacement_mm(double time_s);

}  // namespace hu2022
}  // namespace rowfeed::plant
