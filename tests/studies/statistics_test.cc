// The statistics of summary.json against values worked out by hand or published.
#include "recap/studies/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace recap::studies {
namespace {

// Newcombe, "Two-sided confidence intervals for the single proportion: comparison of seven
// methods", Statistics in Medicine 17 (1998) 857-872, Table II, method 3 (Wilson score
// without continuity correction), examples (a)-(d), given to 4 decimals.
TEST(WilsonInterval, MatchesNewcombesPublishedExamples) {
  struct Case {
    int64_t x, n;
    double low, high;
  };
  for (const Case& c : {Case{81, 263, 0.2553, 0.3662}, Case{15, 148, 0.0624, 0.1605},
                        Case{0, 20, 0.0, 0.1611}, Case{1, 29, 0.0061, 0.1718}}) {
    const Interval ci = WilsonInterval(c.x, c.n);
    EXPECT_NEAR(ci.low, c.low, 5e-5) << c.x << "/" << c.n;
    EXPECT_NEAR(ci.high, c.high, 5e-5) << c.x << "/" << c.n;
  }
}

// 5 of 10 at z = 2 by hand: p = 0.5, z^2/n = 0.4, centre = (0.5 + 0.2) / 1.4 = 0.5,
// half width = 2 / 1.4 * sqrt(0.025 + 0.01) = 0.267261..., so 0.5 -+ 0.2672612.
TEST(WilsonInterval, IsSymmetricAboutOneHalfForHalfSuccesses) {
  const Interval ci = WilsonInterval(5, 10, 2.0);
  EXPECT_NEAR(ci.low, 0.5 - 2.0 / 1.4 * std::sqrt(0.035), 1e-15);
  EXPECT_NEAR(ci.high, 0.5 + 2.0 / 1.4 * std::sqrt(0.035), 1e-15);
}

TEST(WilsonInterval, StaysInsideTheUnitIntervalAtAllOrNothing) {
  EXPECT_EQ(WilsonInterval(20, 20).high, 1.0);
  EXPECT_EQ(WilsonInterval(0, 20).low, 0.0);
  // n successes of n: the lower end is n / (n + z^2) (centre - half width with p = 1).
  const double z = 1.959963984540054;
  EXPECT_NEAR(WilsonInterval(20, 20).low, 20 / (20 + z * z), 1e-12);
  EXPECT_EQ(WilsonInterval(0, 0).low, 0.0);
  EXPECT_EQ(WilsonInterval(0, 0).high, 1.0);
}

// Hyndman and Fan definition 7 on 1..10: h = 9 p, so the median is x[4.5] = 5.5, the 90th
// percentile x[8.1] = 9.1 and the 99th x[8.91] = 9.91 (R: quantile(1:10, c(.5, .9, .99))).
TEST(Percentile, InterpolatesBetweenOrderStatistics) {
  const std::vector<double> shuffled = {7, 3, 10, 1, 5, 2, 9, 4, 8, 6};
  EXPECT_DOUBLE_EQ(Percentile(shuffled, 0.5), 5.5);
  EXPECT_DOUBLE_EQ(Percentile(shuffled, 0.9), 9.1);
  EXPECT_DOUBLE_EQ(Percentile(shuffled, 0.99), 9.91);
  EXPECT_DOUBLE_EQ(Percentile(shuffled, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Percentile(shuffled, 1.0), 10.0);
  EXPECT_DOUBLE_EQ(Percentile({42.0}, 0.99), 42.0);
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
  EXPECT_DOUBLE_EQ(Mean(shuffled), 5.5);
}

// Ties share the average rank: 5, 6, 7, 8, 7 ranks as 1, 2, 3.5, 5, 3.5. Against 1..5:
// deviations (-2, -1, 0, 1, 2) and (-2, -1, 0.5, 2, 0.5), so rho = 8 / sqrt(10 * 9.5).
TEST(SpearmanCorrelation, AveragesTiedRanks) {
  EXPECT_EQ(Ranks({5, 6, 7, 8, 7}), (std::vector<double>{1, 2, 3.5, 5, 3.5}));
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 3, 4, 5}, {5, 6, 7, 8, 7}), 8 / std::sqrt(95.0), 1e-15);
}

TEST(SpearmanCorrelation, IsOneForAnyIncreasingRelationAndUndefinedWithoutSpread) {
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {1, 8, 27, 1000}), 1.0);
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {0.5, 0.25, 0.125, 0.0}), -1.0);
  EXPECT_TRUE(std::isnan(SpearmanCorrelation({1, 1, 1}, {1, 2, 3})));
  EXPECT_TRUE(std::isnan(SpearmanCorrelation({1}, {2})));
}

}  // namespace
}  // namespace recap::studies
