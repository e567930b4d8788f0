#pragma once
/// \file sin and cos of one angle together, inline, for the stepper's load angle and the
/// plugs' swing: the libm calls were a sixth of a scan. fdlibm's kernels (Sun, freely
/// distributable) on [-pi/4, pi/4] after a quadrant step; a test holds them to 1e-15 of libm's.
#include <cmath>

namespace rowfeed::plant::detail {

struct SinCos {
  double sin, cos;
};

/// std::nearbyint(x) in the default rounding mode (to nearest, ties to even), bit for bit,
/// without the libm call (x86-64 before SSE4.1 has no rounding instruction): adding and
/// subtracting 1.5 * 2^52 leaves the nearest whole number for |x| < 2^51; done on |x| and
/// given x's sign back, so that -0.3 gives -0.0 as nearbyint does.
inline double nearest_whole(double x) {
  constexpr double shift = 0x1.8p52;
  const double a = std::fabs(x);
  if (!(a < 0x1p51)) return std::nearbyint(x);  // large, inf or nan
  return std::copysign((a + shift) - shift, x);
}

/// sin and cos of x_rad, |x_rad| <= ~1e5 (a two-part pi/2 reduction).
[[gnu::always_inline]] inline SinCos sin_cos(double x_rad) {
  constexpr double two_over_pi = 6.36619772367581382433e-01;
  constexpr double pio2_hi = 1.57079632673412561417e+00;
  constexpr double pio2_lo = 6.07710050650619224932e-11;
  // Inside (-pi/4, pi/4) the quadrant is 0 and r is x itself: the same bits without the step
  // (the stepper's load angle and the swing's angles are there nearly always).
  const bool small = std::fabs(x_rad) < 0.78539816339744828;  // below pi/4, so k = 0
  const double k = small ? 0.0 : nearest_whole(x_rad * two_over_pi);
  const double r = small ? x_rad : (x_rad - k * pio2_hi) - k * pio2_lo;
  const double z = r * r;
  const double s = r + r * z *
                           (-1.66666666666666324348e-01 +
                            z * (8.33333333332248946124e-03 +
                                 z * (-1.98412698298579493134e-04 +
                                      z * (2.75573137070700676789e-06 +
                                           z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double c = 1.0 - 0.5 * z +
                   z * z *
                       (4.16666666666666019037e-02 +
                        z * (-1.38888888888741095749e-03 +
                             z * (2.48015872894767294178e-05 +
                                  z * (-2.75573143513906633035e-07 +
                                       z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  if (small) return {s, c};
  switch (static_cast<long long>(k) & 3) {
    case 0: return {s, c};
    case 1: return {c, -s};
    case 2: return {-s, -c};
    default: return {-c, s};
  }
}

}  // namespace rowfeed::plant::detail
