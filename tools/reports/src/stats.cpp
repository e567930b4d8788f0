#include "tools/reports/stats.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rowfeed::tools::stats {

Interval wilson(int k, int n, double z) {
  if (k < 0 || n < 0 || k > n) throw std::invalid_argument("wilson: need 0 <= k <= n");
  if (n == 0) return {0.0, 1.0};
  const double nn = n, p = k / nn, z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn)) / denom;
  // At k = 0 (k = n) the lower (upper) end is exactly 0 (1); rounding may leave 1e-17.
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

namespace {

double log_choose(int n, int k) {
  return std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
}

}  // namespace

double fisher_exact_two_sided(int a, int b, int c, int d) {
  if (a < 0 || b < 0 || c < 0 || d < 0) throw std::invalid_argument("fisher: negative cell");
  const int r1 = a + b, r2 = c + d, c1 = a + c, n = r1 + r2;
  if (n == 0) return 1.0;
  // The top-left cell x ranges over [max(0, c1 - r2), min(r1, c1)] with the margins fixed.
  const int lo = std::max(0, c1 - r2), hi = std::min(r1, c1);
  const double log_total = log_choose(n, c1);
  auto log_p = [&](int x) { return log_choose(r1, x) + log_choose(r2, c1 - x) - log_total; };
  const double observed = log_p(a);
  const double limit = observed + std::log1p(1e-7);  // P(x) <= P(observed)·(1 + 1e-7)
  double p = 0.0;
  for (int x = lo; x <= hi; ++x) {
    const double lp = log_p(x);
    if (lp <= limit) p += std::exp(lp);
  }
  return std::min(1.0, p);
}

}  // namespace rowfeed::tools::stats
