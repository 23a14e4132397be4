// The statistics of a study's summary: a binomial proportion's Wilson interval, percentiles
// and Spearman's rank correlation.
//
//   Interval ci = WilsonInterval(873, 1000);         // success rate 87.3% [85.1%, 89.2%]
//   double p90 = Percentile(capture_times, 0.90);     // linear interpolation (see below)
//   double rho = SpearmanCorrelation(mass, t_c);      // NaN when either has no spread
//
// Percentile uses the linear interpolation between order statistics of Hyndman and Fan's
// definition 7 (the default of R's quantile(), NumPy's percentile() and Excel's
// PERCENTILE.INC): with the n values sorted, x[(n - 1) p] interpolated between neighbours.
#pragma once

#include <cstdint>
#include <vector>

namespace recap::studies {

struct Interval {
  double low = 0.0, high = 0.0;
};

// The Wilson score interval for `successes` out of `trials` at z (1.959964: 95%). Unlike the
// normal approximation it stays inside [0, 1] and is sensible at 0 or n successes.
// trials = 0 gives [0, 1].
Interval WilsonInterval(int64_t successes, int64_t trials, double z = 1.959963984540054);

double Mean(const std::vector<double>& values);  // NaN for none
// p in [0, 1]; NaN for no values.
double Percentile(std::vector<double> values, double p);

// Ranks 1..n, ties sharing their average rank.
std::vector<double> Ranks(const std::vector<double>& values);
// Pearson's correlation of the ranks; NaN with fewer than 2 pairs or no spread in x or y.
// With y in {0, 1} it is the rank-biserial (point-biserial on ranks) correlation.
double SpearmanCorrelation(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace recap::studies
