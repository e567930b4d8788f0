#include "plant/claw.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}

ClawDesign ClawDesign::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"pivot_distance_mm", "closed_gap_mm", "stroke_mm", "margin_mm", "plate_gap_mm",
                                "needle_length_mm", "hole_distance_mm", "needle_diameter_mm"});
  ClawDesign d;
  r.read("pivot_distance_mm", d.pivot_distance_mm, 1.0, 1000.0);
  r.read("closed_gap_mm", d.closed_gap_mm, 0.0, 1000.0);
  r.read("stroke_mm", d.stroke_mm, 1.0, 1000.0);
  r.read("margin_mm", d.margin_mm, 0.0, 1000.0);
  r.read("plate_gap_mm", d.plate_gap_mm, 1.0, 1000.0);
  r.read("needle_length_mm", d.needle_length_mm, 1.0, 1000.0);
  r.read("hole_distance_mm", d.hole_distance_mm, 0.0, 1000.0);
  r.read("needle_diameter_mm", d.needle_diameter_mm, 0.1, 100.0);
  if (d.hole_distance_mm >= d.pivot_distance_mm)
    r.fail("hole_distance_mm", "expected < pivot_distance_mm");
  return d;
}

ClawSolution solve_claw_for_beta(double X_mm, double A_mm, double Y_mm, double N_mm, double beta_deg) {
  ClawSolution s;
  const double b = beta_deg * kDeg;
  s.beta_deg = beta_deg;
  s.needle_length_mm = (X_mm - A_mm) / (2.0 * std::sin(b));
  s.plate_gap_mm = s.needle_length_mm - Y_mm - N_mm;
  s.hole_distance_mm = X_mm - 2.0 * s.plate_gap_mm * std::tan(b);
  return s;
}

ClawSolution solve_claw_for_plate_gap(double X_mm, double A_mm, double Y_mm, double N_mm, double H_mm) {
  ClawSolution s;
  s.plate_gap_mm = H_mm;
  s.needle_length_mm = Y_mm + H_mm + N_mm;
  const double b = std::asin((X_mm - A_mm) / (2.0 * s.needle_length_mm));
  s.beta_deg = b / kDeg;
  s.hole_distance_mm = X_mm - 2.0 * H_mm * std::tan(b);
  return s;
}

NeedlePose needle_pose(const ClawDesign& d, double stroke_mm) {
  const double r = std::clamp(stroke_mm, 0.0, d.stroke_mm);
  const double h = d.plate_gap_mm + d.stroke_mm - r;
  // The right-hand needle in the claw's plane: x across from the centre line, z up from the
  // fixed plate. It runs from its pivot through its hole; the tip is Z along it.
  const Eigen::Vector2d pivot(d.pivot_distance_mm / 2.0, h);
  const Eigen::Vector2d hole(d.hole_distance_mm / 2.0, 0.0);
  const Eigen::Vector2d to_hole = hole - pivot;
  const double b = std::atan(to_hole.x() / to_hole.y());  // from vertical: tan b = (X - L) / (2 h)
  const Eigen::Vector2d along(-std::sin(b), -std::cos(b));  // unit, pivot to tip
  const Eigen::Vector2d tip = pivot + d.needle_length_mm * along;
  NeedlePose p;
  p.beta_deg = b / kDeg;
  p.tip_gap_mm = 2.0 * tip.x();  // the left needle mirrors it
  p.tip_below_plate_mm = -tip.y();
  return p;
}

namespace hu2022 {

double recurdyn_step(double time_s, double t0_s, double h0, double t1_s, double h1) {
  if (time_s <= t0_s) return h0;
  if (time_s >= t1_s) return h1;
  const double d = (time_s - t0_s) / (t1_s - t0_s);
  return h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d);
}

FingerClawEq1 evaluate_eq1(const FingerClaw& c) {
  FingerClawEq1 e;
  const double dl = c.L1_mm - c.L2_mm;
  const double a = std::atan(dl / (2.0 * c.H2_mm));
  const double ac = c.alpha_closed_deg * kDeg;
  e.alpha_open_deg = a / kDeg;
  e.H2_closed_mm = dl / (2.0 * std::tan(ac));
  e.L4_closed_mm = c.L3_mm - dl / (2.0 * std::sin(ac));
  e.D_open_mm = c.L3_mm * std::cos(a) - c.H2_mm + c.H1_mm;
  e.residual_eq1_mm = 2.0 * (c.L3_mm - c.L4_mm) * std::sin(a) + c.L2_mm - c.L1_mm;
  e.residual_eq3_mm = e.L4_closed_mm * std::cos(ac) - (c.L4_mm * std::cos(a) + c.H2_mm - e.H2_closed_mm);
  return e;
}

double finger_tip_distance_mm(double clamp_stroke_mm, double full_stroke_mm) {
  const double f = std::clamp(clamp_stroke_mm / full_stroke_mm, 0.0, 1.0);
  return kFingerTipOpenMm + (kFingerTipClosedMm - kFingerTipOpenMm) * f;
}

Table3Row table3(int depth_mm) {
  // HU et al. 2022 Table 3: ramp and clamp-start times per insertion depth 27..36 mm.
  static constexpr double ramp[] = {0.168, 0.171, 0.175, 0.179, 0.182, 0.186, 0.189, 0.193, 0.196, 0.200};
  static constexpr double clamp[] = {0.071, 0.075, 0.079, 0.082, 0.086, 0.089, 0.093, 0.096, 0.100, 0.104};
  if (depth_mm < 27 || depth_mm > 36)
    throw rowfeed::ConfigError("HU et al. 2022 Table 3: insertion depth expected 27..36 mm, got " +
                               std::to_string(depth_mm));
  const auto i = static_cast<std::size_t>(depth_mm - 27);
  Table3Row r;
  r.depth_mm = depth_mm;
  r.stroke_mm = depth_mm + 20.0;
  r.ramp_s = ramp[i];
  r.clamp_start_s = clamp[i];
  return r;
}

double insertion_mm(const Table3Row& row, double time_s, double hold_until_s) {
  // The paper's second STEP runs from -s to 0; summed literally it would double the stroke
  // before T, so it is taken as the increment from its start value (the motion it draws).
  return recurdyn_step(time_s, 0.0, 0.0, row.ramp_s, -row.stroke_mm) +
         (recurdyn_step(time_s, hold_until_s, -row.stroke_mm, hold_until_s + row.ramp_s, 0.0) + row.stroke_mm);
}

double insertion_34mm(double time_s, double hold_until_s) { return insertion_mm(table3(34), time_s, hold_until_s); }

double clamp_mm(const Table3Row& row, double time_s) {
  return recurdyn_step(time_s, row.clamp_start_s, 0.0, row.clamp_start_s + 0.2, 50.0);
}

double clamp_displacement_mm(double time_s) { return clamp_mm(table3(34), time_s); }

}  // namespace hu2022
}  // namespace rowfeed::plant
