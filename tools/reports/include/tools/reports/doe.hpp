#pragma once
/// \file Design of experiments: orthogonal arrays, the range analysis and the analysis of
/// variance of TIAN 2023 (its Tables 3-5), and the distributions they need (regularized
/// incomplete beta, F and Student t). Pure functions, no runs and no I/O.
#include <optional>
#include <string>
#include <vector>

namespace rowfeed::tools::doe {

/// Levels of each run, 0-based: levels[run][factor].
using LevelTable = std::vector<std::vector<int>>;

/// The L9(3^4) orthogonal array in TIAN 2023 Table 3's row order (columns A B C D).
const LevelTable& l9();

/// Whether every pair of columns holds each pair of levels equally often (and every column
/// each level equally often): the property that lets a main effect be read off the runs.
bool is_orthogonal(const LevelTable& table, int levels);

/// Every combination of the factors' levels (the first factor varies slowest).
LevelTable full_factorial(const std::vector<int>& levels_per_factor);

/// One factor of a range analysis: K_i is the SUM of the response over the runs at level i
/// (as TIAN 2023 Table 4 prints them: 256.94 = 79.86 + 89.58 + 87.50), k_i their mean.
struct RangeRow {
  std::vector<double> k_sum;   ///< K_1 … K_L, response units × runs
  std::vector<double> k_mean;  ///< k_1 … k_L, response units
  std::vector<int> runs;       ///< runs at each level
  double range = 0;            ///< R = max K - min K (of the sums, as Table 4)
  int best_level = 0;          ///< 0-based level of the largest K (larger response is better)
};

/// Range analysis of response y (one value per run) over `table`. Requires y.size() ==
/// table.size() and levels in [0, levels_per_factor[f]).
std::vector<RangeRow> range_analysis(const LevelTable& table, const std::vector<int>& levels_per_factor,
                                     const std::vector<double>& y);

/// Factor indices ordered by range, largest first (ties: the earlier factor first).
std::vector<int> factor_order(const std::vector<RangeRow>& rows);

/// One source of an analysis of variance.
struct AnovaRow {
  double ss = 0;                 ///< sum of squares, response units²
  int df = 0;                    ///< degrees of freedom
  double ms = 0;                 ///< mean square = ss / df
  std::optional<double> f, p;    ///< F = ms / ms_error and P(F' > F); absent for the error's own rows
  bool pooled_into_error = false;  ///< this factor is the error term (see Anova)
};

/// A main-effects analysis of variance. SS_f = Σ_i K_i² / n_i - T² / N (T the grand total,
/// N the runs). When the runs leave residual degrees of freedom (replicates, or unused
/// columns) the error is the residual, SS_total - Σ SS_f. When they leave none (L9(3^4) with
/// four factors and one run each) the factor with the smallest SS is pooled as the error,
/// which is what TIAN 2023 Table 5 does with factor B (moisture). With one factor and no
/// residual there is no error term (no F).
struct Anova {
  std::vector<AnovaRow> factors;
  double ss_error = 0, ms_error = 0;
  int df_error = 0;
  bool residual_error = false;  ///< the error is the residual, not a pooled factor
  double ss_total = 0;
  int df_total = 0;
};
Anova anova(const LevelTable& table, const std::vector<int>& levels_per_factor, const std::vector<double>& y);

/// "**" p < 0.01, "*" p < 0.05, "" otherwise (TIAN 2023 marks 0.01 with **).
std::string significance(std::optional<double> p);

/// The regularized incomplete beta function I_x(a, b), a, b > 0, x in [0, 1]: a continued
/// fraction (modified Lentz) on whichever side of the mean converges, log-beta by lgamma.
/// Relative accuracy about 1e-12.
double incomplete_beta(double a, double b, double x);

/// P(F > f) for F with (d1, d2) degrees of freedom.
double f_survival(double f, double d1, double d2);
/// P(|T| > t) for Student's t with df degrees of freedom.
double t_two_sided_p(double t, double df);
/// The t with P(|T| > t) = alpha (e.g. 0.05 → the 95 % two-sided quantile), by bisection.
double t_critical(double alpha, double df);

/// Mean and the half-width of its Student-t 95 % interval over `x` (half-width absent for
/// fewer than two values).
struct MeanCi {
  double mean = 0;
  std::optional<double> half_width;
};
MeanCi mean_ci95(const std::vector<double>& x);

}  // namespace rowfeed::tools::doe
