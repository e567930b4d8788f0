// Wilson score intervals and Fisher's exact test against values worked by hand.
#include <catch2/catch.hpp>

#include "tools/reports/stats.hpp"

using namespace rowfeed::tools::stats;
using Catch::Matchers::WithinAbs;

TEST_CASE("wilson: 0 of 138 is [0, z^2/(n+z^2)] = [0, 2.708 %]") {
  const Interval i = wilson(0, 138);
  CHECK(i.lo == 0.0);
  // k = 0: hi = (z²/n)/(1+z²/n) = 3.841459/141.841459 = 0.0270828
  CHECK_THAT(i.hi, WithinAbs(0.0270828, 1e-6));
}

TEST_CASE("wilson: 4 of 141, worked by hand") {
  // p = 0.0283688, z²/n = 0.0272444, denominator 1.0272444;
  // centre = (p + z²/2n)/den = (0.0283688 + 0.0136222)/1.0272444 = 0.0408774;
  // half = z·sqrt(p(1-p)/n + z²/4n²)/den = 1.959964·sqrt(1.95488e-4 + 4.83056e-5)/1.0272444 = 0.0297910
  const Interval i = wilson(4, 141);
  CHECK_THAT(i.lo, WithinAbs(0.0110862, 1e-4));
  CHECK_THAT(i.hi, WithinAbs(0.0706684, 1e-4));
  // and tighter than the 1e-4 the brief asks: the same numbers to 1e-6
  CHECK_THAT(i.lo, WithinAbs(0.01108620, 1e-6));
  CHECK_THAT(i.hi, WithinAbs(0.07066843, 1e-6));
}

TEST_CASE("wilson: all successes mirror no successes, n = 0 knows nothing") {
  const Interval none = wilson(0, 138), all = wilson(138, 138);
  CHECK(all.hi == 1.0);
  CHECK_THAT(all.lo, WithinAbs(1.0 - none.hi, 1e-12));
  const Interval mid = wilson(1, 140);  // 0.7 %: the interval is skewed to the right of p
  CHECK_THAT(mid.lo, WithinAbs(0.00126200, 1e-6));
  CHECK_THAT(mid.hi, WithinAbs(0.03934839, 1e-6));
  CHECK(wilson(0, 0).lo == 0.0);
  CHECK(wilson(0, 0).hi == 1.0);
  CHECK_THROWS(wilson(5, 4));
}

TEST_CASE("fisher: the lady tasting tea, 3 1 / 1 3, two-sided p = 34/70") {
  // Margins 4/4 of 8: P(x) = C(4,x)C(4,4-x)/70 = 1, 16, 36, 16, 1 (/70). The observed x = 3 has
  // 16/70; the tables no more likely are x = 0, 1, 3, 4 (x = 1 ties it): (1+16+16+1)/70.
  CHECK_THAT(fisher_exact_two_sided(3, 1, 1, 3), WithinAbs(34.0 / 70.0, 1e-12));
  CHECK_THAT(fisher_exact_two_sided(3, 1, 1, 3), WithinAbs(0.4857, 1e-4));
}

TEST_CASE("fisher: an asymmetric table, 1 9 / 11 3, worked by hand") {
  // Rows 10 and 14, first column 12, N = 24: C(24,12) = 2704156 tables. Numerators
  // C(10,x)C(14,12-x) for x = 0..10: 91, 3640, 45045, 240240, 630630, 864864, 630630, 240240,
  // 45045, 3640, 91. The observed x = 1 has 3640; no more likely: x = 0, 1, 9, 10.
  const double p = (91.0 + 3640 + 3640 + 91) / 2704156.0;  // 0.0027595
  CHECK_THAT(fisher_exact_two_sided(1, 9, 11, 3), WithinAbs(p, 1e-10));
  // the same table transposed or with its rows swapped gives the same p
  CHECK_THAT(fisher_exact_two_sided(1, 11, 9, 3), WithinAbs(p, 1e-10));
  CHECK_THAT(fisher_exact_two_sided(11, 3, 1, 9), WithinAbs(p, 1e-10));
}

TEST_CASE("fisher: a simulation's pooled drop failures against the trial's 4 of 141") {
  // 13 of 1400 vs 4 of 141: p = 0.0623949 (exact rational arithmetic over the hypergeometric
  // terms); close to 0.05 but not below it.
  const double p = fisher_exact_two_sided(13, 1400 - 13, 4, 141 - 4);
  CHECK_THAT(p, WithinAbs(0.0623949, 1e-6));
  CHECK(p > 0.05);
  // no events on either side: nothing to tell them apart
  CHECK(fisher_exact_two_sided(0, 690, 0, 138) == 1.0);
  CHECK(fisher_exact_two_sided(0, 0, 0, 0) == 1.0);
  // as far out as a table can be: only it and its mirror (x = 0) are as unlikely, 1/252 each
  CHECK_THAT(fisher_exact_two_sided(5, 0, 0, 5), WithinAbs(2.0 / 252.0, 1e-12));
}
