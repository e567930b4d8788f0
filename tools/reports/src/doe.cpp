#include "tools/reports/doe.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace rowfeed::tools::doe {

const LevelTable& l9() {
  // TIAN 2023 Table 3, levels 1-3 written 0-2: A tray, B moisture, C height, D depth.
  static const LevelTable t = {{0, 0, 0, 0}, {0, 1, 2, 1}, {0, 2, 1, 2}, {1, 0, 2, 2}, {1, 1, 1, 0},
                               {1, 2, 0, 1}, {2, 0, 1, 1}, {2, 1, 0, 2}, {2, 2, 2, 0}};
  return t;
}

bool is_orthogonal(const LevelTable& table, int levels) {
  if (table.empty()) return false;
  const std::size_t cols = table.front().size();
  for (const auto& row : table)
    if (row.size() != cols) return false;
  const std::size_t n = table.size();
  if (n % static_cast<std::size_t>(levels * levels) != 0) return false;
  const std::size_t per_pair = n / static_cast<std::size_t>(levels * levels);
  for (std::size_t a = 0; a < cols; ++a)
    for (std::size_t b = a + 1; b < cols; ++b) {
      std::map<std::pair<int, int>, std::size_t> seen;
      for (const auto& row : table) {
        if (row[a] < 0 || row[a] >= levels || row[b] < 0 || row[b] >= levels) return false;
        ++seen[{row[a], row[b]}];
      }
      if (seen.size() != static_cast<std::size_t>(levels * levels)) return false;
      for (const auto& [pair, count] : seen)
        if (count != per_pair) return false;
    }
  return true;
}

LevelTable full_factorial(const std::vector<int>& levels_per_factor) {
  LevelTable out;
  std::vector<int> row(levels_per_factor.size(), 0);
  if (levels_per_factor.empty()) return out;
  for (int l : levels_per_factor)
    if (l < 1) return out;
  for (;;) {
    out.push_back(row);
    int f = static_cast<int>(row.size()) - 1;  // the last factor varies fastest
    while (f >= 0 && ++row[f] == levels_per_factor[f]) row[f--] = 0;
    if (f < 0) return out;
  }
}

namespace {

void check_shape(const LevelTable& table, const std::vector<int>& levels, const std::vector<double>& y) {
  if (table.size() != y.size()) throw std::invalid_argument("doe: one response per run expected");
  for (const auto& row : table) {
    if (row.size() != levels.size()) throw std::invalid_argument("doe: a run without every factor's level");
    for (std::size_t f = 0; f < row.size(); ++f)
      if (row[f] < 0 || row[f] >= levels[f]) throw std::invalid_argument("doe: a level out of range");
  }
}

}  // namespace

std::vector<RangeRow> range_analysis(const LevelTable& table, const std::vector<int>& levels_per_factor,
                                     const std::vector<double>& y) {
  check_shape(table, levels_per_factor, y);
  std::vector<RangeRow> out;
  for (std::size_t f = 0; f < levels_per_factor.size(); ++f) {
    RangeRow r;
    const auto L = static_cast<std::size_t>(levels_per_factor[f]);
    r.k_sum.assign(L, 0.0);
    r.runs.assign(L, 0);
    for (std::size_t k = 0; k < table.size(); ++k) {
      r.k_sum[table[k][f]] += y[k];
      ++r.runs[table[k][f]];
    }
    r.k_mean.resize(L);
    for (std::size_t i = 0; i < L; ++i) r.k_mean[i] = r.runs[i] ? r.k_sum[i] / r.runs[i] : 0.0;
    const auto [lo, hi] = std::minmax_element(r.k_sum.begin(), r.k_sum.end());
    r.range = *hi - *lo;
    r.best_level = static_cast<int>(hi - r.k_sum.begin());
    // the first of equal maxima
    for (std::size_t i = 0; i < L; ++i)
      if (r.k_sum[i] == *hi) {
        r.best_level = static_cast<int>(i);
        break;
      }
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<int> factor_order(const std::vector<RangeRow>& rows) {
  std::vector<int> order(rows.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rows[a].range > rows[b].range; });
  return order;
}

Anova anova(const LevelTable& table, const std::vector<int>& levels_per_factor, const std::vector<double>& y) {
  check_shape(table, levels_per_factor, y);
  Anova a;
  const double n = static_cast<double>(y.size());
  const double total = std::accumulate(y.begin(), y.end(), 0.0);
  const double ct = total * total / n;  // correction term T²/N
  double sum_sq = 0;
  for (double v : y) sum_sq += v * v;
  // Sums of squares are differences of numbers of the size of sum_sq: below this they are
  // round-off (an effect of exactly nothing would otherwise get an F of 1e-12 / 0 = inf).
  const double noise = 1e-12 * sum_sq;
  auto clean = [noise](double ss) { return ss < noise ? 0.0 : ss; };
  a.ss_total = clean(sum_sq - ct);
  a.df_total = static_cast<int>(y.size()) - 1;
  const auto ranges = range_analysis(table, levels_per_factor, y);
  double ss_factors = 0;
  int df_factors = 0;
  for (std::size_t f = 0; f < ranges.size(); ++f) {
    AnovaRow row;
    double s = 0;
    for (std::size_t i = 0; i < ranges[f].k_sum.size(); ++i)
      if (ranges[f].runs[i] > 0) s += ranges[f].k_sum[i] * ranges[f].k_sum[i] / ranges[f].runs[i];
    row.ss = clean(s - ct);
    row.df = levels_per_factor[f] - 1;
    row.ms = row.df > 0 ? row.ss / row.df : 0.0;
    ss_factors += row.ss;
    df_factors += row.df;
    a.factors.push_back(row);
  }
  a.df_error = a.df_total - df_factors;
  if (a.df_error > 0) {
    a.residual_error = true;
    a.ss_error = clean(a.ss_total - ss_factors);
  } else if (a.factors.size() >= 2) {
    // No residual: pool the factor with the smallest SS as the error (TIAN 2023 Table 5).
    std::size_t smallest = 0;
    for (std::size_t f = 1; f < a.factors.size(); ++f)
      if (a.factors[f].ss < a.factors[smallest].ss) smallest = f;
    a.factors[smallest].pooled_into_error = true;
    a.ss_error = a.factors[smallest].ss + clean(a.ss_total - ss_factors);
    a.df_error = a.factors[smallest].df + a.df_error;
  } else {
    a.df_error = 0;
    return a;  // one factor, no replicates: nothing to test against
  }
  a.ms_error = a.df_error > 0 ? a.ss_error / a.df_error : 0.0;
  for (auto& row : a.factors) {
    if (row.pooled_into_error || row.df == 0 || a.df_error == 0) continue;
    if (a.ms_error > 0) {
      row.f = row.ms / a.ms_error;
      row.p = f_survival(*row.f, row.df, a.df_error);
    } else if (row.ms > 0) {
      row.f = std::numeric_limits<double>::infinity();
      row.p = 0.0;
    }
  }
  return a;
}

std::string significance(std::optional<double> p) {
  if (!p) return "";
  if (*p < 0.01) return "**";
  if (*p < 0.05) return "*";
  return "";
}

namespace {

// The continued fraction of I_x(a, b) (without its front factor), evaluated by the modified
// Lentz method: d_{2m+1} = -(a+m)(a+b+m)x / ((a+2m)(a+2m+1)), d_{2m} = m(b-m)x / ((a+2m-1)(a+2m)).
double beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-15;
  double f = 1.0, c = 1.0, d = 0.0;
  for (int i = 0; i <= 2000; ++i) {
    double num;
    if (i == 0) {
      num = 1.0;
    } else {
      const int m = i / 2;
      if (i % 2 == 0)
        num = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
      else
        num = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
    }
    d = 1.0 + num * d;
    if (std::fabs(d) < tiny) d = tiny;
    d = 1.0 / d;
    c = 1.0 + num / c;
    if (std::fabs(c) < tiny) c = tiny;
    const double cd = c * d;
    f *= cd;
    if (std::fabs(1.0 - cd) < eps) break;
  }
  return f - 1.0;
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
  if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1)) throw std::invalid_argument("incomplete_beta: bad argument");
  if (x == 0.0) return 0.0;
  if (x == 1.0) return 1.0;
  // The fraction converges fast for x below the mean (a+1)/(a+b+2); above it, use symmetry.
  if (x > (a + 1.0) / (a + b + 2.0)) return 1.0 - incomplete_beta(b, a, 1.0 - x);
  const double log_front = a * std::log(x) + b * std::log1p(-x) - (std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b));
  return std::clamp(std::exp(log_front) * beta_fraction(a, b, x) / a, 0.0, 1.0);
}

double f_survival(double f, double d1, double d2) {
  if (!(f > 0)) return 1.0;
  if (std::isinf(f)) return 0.0;
  return incomplete_beta(d2 / 2.0, d1 / 2.0, d2 / (d2 + d1 * f));
}

double t_two_sided_p(double t, double df) {
  if (std::isinf(t)) return 0.0;
  return incomplete_beta(df / 2.0, 0.5, df / (df + t * t));
}

double t_critical(double alpha, double df) {
  double lo = 0.0, hi = 1.0;
  while (t_two_sided_p(hi, df) > alpha) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (t_two_sided_p(mid, df) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

MeanCi mean_ci95(const std::vector<double>& x) {
  MeanCi r;
  if (x.empty()) return r;
  r.mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
  if (x.size() < 2) return r;
  double ss = 0;
  for (double v : x) ss += (v - r.mean) * (v - r.mean);
  const double n = static_cast<double>(x.size());
  const double sd = std::sqrt(ss / (n - 1.0));
  r.half_width = t_critical(0.05, n - 1.0) * sd / std::sqrt(n);
  return r;
}

}  // namespace rowfeed::tools::doe
