// Number formatting (recap/common/format.h): the shortest text that reads back as the same
// double, whether returned (FormatNumber) or appended (AppendNumber, the CSV writers').
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>

#include "recap/common/format.h"

namespace recap::common {
namespace {

TEST(FormatNumber, IsTheShortestTextThatReadsBackAsTheSameDouble) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(12.5), "12.5");
  EXPECT_EQ(FormatNumber(1e-7), "1e-07");
  EXPECT_EQ(FormatNumber(-0.0), "-0");
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> exponent(-300, 300), mantissa(-1, 1);
  for (int i = 0; i < 2000; ++i) {
    const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
    const std::string text = FormatNumber(v);
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), v) << text;
    // At most 17 significant digits, a sign, a point and an exponent.
    EXPECT_LE(text.size(), 24u) << text;
  }
}

TEST(AppendNumber, AppendsExactlyWhatFormatNumberReturns) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> exponent(-300, 300), mantissa(-1, 1);
  std::string out = "t,", expected = "t,";
  for (int i = 0; i < 2000; ++i) {
    const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
    AppendNumber(out, v);
    expected += FormatNumber(v);
    out += ',';
    expected += ',';
  }
  for (double v : {0.0, -0.0, 1.0, 0.1, 45.362393, std::numeric_limits<double>::max(),
                   std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::infinity()}) {
    AppendNumber(out, v);
    expected += FormatNumber(v);
  }
  EXPECT_EQ(out, expected);
}

}  // namespace
}  // namespace recap::common
