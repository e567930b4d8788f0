#pragma once
/// \file Rounding without libm calls, for counts taken every plant sub-step (x86-64 before
/// SSE4.1 has no rounding instruction, so std::llround is a call).
#include <cmath>
#include <cstdint>

namespace rowfeed {

/// std::llround(x), half away from zero, bit for bit: below 2^52 the truncation is exact and
/// so is x minus it (a double's fraction); larger, inf or NaN go to std::llround.
inline std::int64_t round_half_away(double x) {
  if (!(std::fabs(x) < 0x1p52)) return std::llround(x);
  auto t = static_cast<std::int64_t>(x);
  const double f = x - static_cast<double>(t);
  if (f >= 0.5) ++t;
  else if (f <= -0.5) --t;
  return t;
}

}  // namespace rowfeed
