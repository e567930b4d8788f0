#pragma once
/// \file Statistics for pooled cycle tests: binomial proportions with Wilson score intervals
/// and Fisher's exact test on a 2x2 table.
namespace rowfeed::tools::stats {

/// z of a two-sided 95 % interval.
inline constexpr double kZ95 = 1.959964;

struct Interval {
  double lo = 0, hi = 0;
};

/// Wilson score interval of k successes in n trials:
/// (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), p = k/n; clamped to [0, 1].
/// n = 0 gives [0, 1] (nothing known). Requires 0 <= k <= n.
Interval wilson(int k, int n, double z = kZ95);

/// Fisher's exact test, two-sided, of the table
///     a b
///     c d
/// (rows: the two samples, columns: event / no event). The p-value is the sum of the
/// hypergeometric probabilities (margins fixed) of every table no more likely than the observed
/// one, with a relative tolerance of 1e-7 so that ties are counted; computed with log-factorials
/// (std::lgamma). Requires a, b, c, d >= 0; an empty table gives 1.
double fisher_exact_two_sided(int a, int b, int c, int d);

}  // namespace rowfeed::tools::stats
