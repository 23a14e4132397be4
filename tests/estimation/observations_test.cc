// The observation log: what the simulator writes is what the estimator reads, and bad logs
// are rejected with the line and column at fault.
#include <gtest/gtest.h>

#include <cmath>

#include "paper_logs.h"
#include "recap/estimation/estimator.h"

namespace recap::estimation {
namespace {

using testing::kDeg;
using testing::PaperLog;
using testing::PaperRun;

TEST(ObservationLog, SamplesExactlyAtTheRateWithTheLastLinkAngleOfMODEL2) {
  const ObservationLog log = PaperLog();
  ASSERT_GT(log.samples.size(), 4000u);
  for (size_t i = 0; i < log.samples.size(); ++i) {
    ASSERT_NEAR(log.samples[i].t, 0.01 * static_cast<double>(i), 1e-9) << i;
  }
  // At t = 0 the paper's joint angles put link 3 of arm 1 along +x and of arm 2 along -x
  // (MODEL.md 2, "check of the convention").
  EXPECT_NEAR(std::remainder(log.samples[0].arms[0].angle, 2 * M_PI), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(std::remainder(log.samples[0].arms[1].angle, 2 * M_PI)), M_PI, 1e-12);
  EXPECT_NEAR(log.meta.target_radius, 0.35, 0);
  EXPECT_NEAR(log.meta.tip_radius[1], 0.1, 0);
  ASSERT_TRUE(log.meta.truth.has_value());
  EXPECT_EQ(log.meta.truth->mass, 50.0);
}

TEST(ObservationLog, AttitudeIsUnwrappedAcrossTheMotionCaptureWrap) {
  // The target spins at 10 deg/s for tens of seconds: its attitude passes pi and the log
  // wraps it; the reader's attitude must stay continuous (steps well below a degree).
  const ObservationLog log = PaperLog();
  double largest_step = 0;
  for (size_t i = 1; i < log.samples.size(); ++i) {
    largest_step =
        std::max(largest_step, std::abs(log.samples[i].target.z() - log.samples[i - 1].target.z()));
  }
  EXPECT_LT(largest_step, 0.5 * kDeg);
  EXPECT_GT(std::abs(log.samples.back().target.z() - log.samples.front().target.z()), 0.5);
}

TEST(ObservationLog, NoiseHasTheRequestedSigmaAndDependsOnlyOnTheSeed) {
  const ObservationLog clean = PaperLog(0, 0, 1);
  const ObservationLog a = PaperLog(1e-3, 0.5 * kDeg, 5), b = PaperLog(1e-3, 0.5 * kDeg, 5);
  double sx = 0, sa = 0;
  for (size_t i = 0; i < clean.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].target, b.samples[i].target);
    sx += std::pow(a.samples[i].target.x() - clean.samples[i].target.x(), 2);
    sa += std::pow(a.samples[i].target.z() - clean.samples[i].target.z(), 2);
    EXPECT_EQ(a.samples[i].arms[0].tip, clean.samples[i].arms[0].tip);  // encoders: exact
  }
  const double n = static_cast<double>(clean.samples.size());
  EXPECT_NEAR(std::sqrt(sx / n), 1e-3, 0.05e-3);
  EXPECT_NEAR(std::sqrt(sa / n), 0.5 * kDeg, 0.05 * 0.5 * kDeg);
}

TEST(ObservationLog, MalformedLogsNameTheProblem) {
  const std::string header =
      "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
      "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
  try {
    ParseObservationCsv("t_s,target_x_m\n0,1\n", "a.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("missing column target_y_m"), std::string::npos);
  }
  try {
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0.01,0,x,0,0,0,0,0,0,0\n", "b.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("b.csv:3: column 3"), std::string::npos) << e.what();
  }
  try {
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0\n", "c.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("does not increase"), std::string::npos);
  }
}

TEST(Estimate, ALogWithoutImpactIsRejectedNamingWhatCannotBeIdentified) {
  // The approach only: the log ends 0.2 s before the first contact (which comes at about
  // 1 s, so a whole second earlier would leave no sample at all).
  ObservationLog log = PaperLog(1e-3, 0.5 * kDeg, 3);
  const double first_onset = PaperRun().impact_log.at(0).onset;
  while (!log.samples.empty() && log.samples.back().t > first_onset - 0.2) log.samples.pop_back();
  ASSERT_GT(log.samples.size(), 50u);
  try {
    Estimate(log, EstimationOptions{});
    FAIL() << "a log without impact was fitted";
  } catch (const NotIdentifiable& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no impact"), std::string::npos) << m;
    EXPECT_NE(m.find("mass, inertia and friction cannot be identified"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace recap::estimation
