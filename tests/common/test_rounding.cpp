#include <catch2/catch.hpp>

#include <cmath>

#include "common/rounding.hpp"

TEST_CASE("round_half_away is llround, bit for bit", "[rounding]") {
  using rowfeed::round_half_away;
  int differ = 0;
  for (int i = -400000; i <= 400000; ++i) {
    const double x = i * 0.00125;  // halves (k + 0.5) every 400 values, both signs
    if (round_half_away(x) != std::llround(x)) ++differ;
  }
  CHECK(differ == 0);
  for (double x : {0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 0.49999999999999994, -0.49999999999999994, 4503599627370495.5,
                   -4503599627370495.5, 0x1p52 - 1.0, 0x1p52, 0x1p52 + 2.0, 1e15 + 0.5, -1e15 - 0.5, 0.0, -0.0,
                   1e-300, 123456789.49999997}) {
    INFO("x = " << x);
    CHECK(round_half_away(x) == std::llround(x));
  }
}
