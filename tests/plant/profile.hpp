#pragma once
// Test helper: a trapezoidal move in closed form (what the PLC's pulse output would command).
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace rowfeed::plant::test {

struct Trapezoid {
  double distance_mm, speed_mm_s, accel_mm_s2, start_s = 0.0, from_mm = 0.0;
  double ramp_s() const { return speed_mm_s / accel_mm_s2; }
  double duration_s() const { return ramp_s() + std::abs(distance_mm) / speed_mm_s; }
  double position_mm(double t_s) const {
    const double t = std::clamp(t_s - start_s, 0.0, duration_s());
    const double tr = ramp_s(), T = duration_s();
    double x;
    if (t < tr) x = 0.5 * accel_mm_s2 * t * t;
    else if (t < T - tr) x = 0.5 * accel_mm_s2 * tr * tr + speed_mm_s * (t - tr);
    else x = std::abs(distance_mm) - 0.5 * accel_mm_s2 * (T - t) * (T - t);
    return from_mm + (distance_mm >= 0 ? x : -x);
  }
  std::int64_t steps(double t_s, double steps_per_mm) const {
    return std::llround(position_mm(t_s) * steps_per_mm);
  }
};

}  // namespace rowfeed::plant::test
