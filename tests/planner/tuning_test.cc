// Tuning of the capture controller (tuning.h): the objective ranks runs as documented, robust
// sampling is reproducible and reduces to nominal tuning, tuning paper-simulation does no
// worse than the paper's parameters, and the landscape grid matches direct simulations.
#include <gtest/gtest.h>

#include <cmath>

#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"
#include "recap/planner/tuning.h"

namespace recap::planner {
namespace {

constexpr double kPaperCaptureTime = 45.362;  // MODEL.md 7.1, the paper's θ_h = 40°, k_h = 10

TEST(CaptureObjective, IsTheCaptureTimeForACaptureAndRanksFailuresByRemainingMotion) {
  const Scenario s = PaperSimulationScenario();
  RunResult captured;
  captured.outcome = Outcome::kCaptured;
  captured.capture_time = 44.0;
  EXPECT_DOUBLE_EQ(CaptureObjective(captured, s), 44.0);

  // Initial relative speed |ω_t0| r_t = 10°/s · 0.35 m.
  const double v0 = 10 * M_PI / 180 * 0.35;
  RunResult slow;
  slow.outcome = Outcome::kTimeout;
  slow.final_relative_speed = 0.1 * v0;
  RunResult fast = slow;
  fast.final_relative_speed = 0.5 * v0;
  EXPECT_NEAR(CaptureObjective(slow, s), 120 + 120 * 0.1, 1e-9);
  EXPECT_NEAR(CaptureObjective(fast, s), 120 + 120 * 0.5, 1e-9);
  // Half the spin left counts like half the initial speed.
  RunResult spinning;
  spinning.outcome = Outcome::kEscaped;
  spinning.final_target_spin = -5 * M_PI / 180;
  EXPECT_NEAR(CaptureObjective(spinning, s), 120 + 60, 1e-9);
  RunResult fault;
  fault.outcome = Outcome::kFault;
  EXPECT_DOUBLE_EQ(CaptureObjective(fault, s), 360.0);
  EXPECT_GT(CaptureObjective(fault, s), CaptureObjective(fast, s));
}

TEST(SoftCaptureTime, CountsTimeWeightedByEnergyOverEnergyPlusThreshold) {
  // A target spinning at a constant rate for 10 s keeps E = E0: weight 1/(1 + f) throughout.
  const Scenario s = PaperSimulationScenario();
  RunResult run;
  run.outcome = Outcome::kCaptured;
  for (int k = 0; k <= 100; ++k) {
    Sample x;
    x.t = 0.1 * k;
    x.target_rate = 0.2;
    run.samples.push_back(x);
  }
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 10.0 / 1.01, 1e-9);
  // A run that ends without capture counts its last state until t_max.
  run.outcome = Outcome::kTimeout;
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 120.0 / 1.01, 1e-9);
  // The target at rest relative to a chaser moving with it: weight 0 after the first sample.
  for (Sample& x : run.samples) {
    if (x.t > 0) x.target_rate = 0;
  }
  run.outcome = Outcome::kCaptured;
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 0.5 * 0.1 / 1.01, 1e-9);
}

TEST(SampleTargets, DrawsTheSameTargetsForTheSameSeedAndNominalWithoutSpread) {
  const Scenario s = PaperSimulationScenario();
  RobustOptions r;
  r.samples = 1;
  const std::vector<Scenario> one = SampleTargets(s, r);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].model.target.mass, s.model.target.mass);
  EXPECT_EQ(one[0].initial.target_offset, s.initial.target_offset);
  EXPECT_EQ(one[0].initial.target_spin, s.initial.target_spin);

  r.samples = 20;
  r.spread = {0.1, 0.1, 0.2, 0.1, 0.005};
  const std::vector<Scenario> a = SampleTargets(s, r), b = SampleTargets(s, r);
  r.seed = 2;
  const std::vector<Scenario> c = SampleTargets(s, r);
  double mean_mass = 0;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(a[i].model.target.mass, b[i].model.target.mass);
    EXPECT_EQ(a[i].initial.target_offset, b[i].initial.target_offset);
    EXPECT_NE(a[i].model.target.mass, c[i].model.target.mass);
    EXPECT_NEAR(a[i].model.target.mass, 50, 50 * 0.1 * 3 + 1e-12);  // clipped at 3 sigma
    mean_mass += a[i].model.target.mass / 20;
  }
  EXPECT_NEAR(mean_mass, 50, 3 * 5 / std::sqrt(20.0));
}

TuningOptions ThetaHKh(const char* algorithm, int budget) {
  TuningOptions o;
  o.parameters = {DefaultRange(TuningParameter::kThetaH), DefaultRange(TuningParameter::kKh)};
  o.optimizer.algorithm = algorithm;
  o.optimizer.max_evaluations = budget;
  return o;
}

TEST(Tune, RobustModeWithOneUnspreadSampleEqualsNominalTuning) {
  const Scenario s = PaperSimulationScenario();
  TuningOptions nominal = ThetaHKh("bobyqa", 5);
  TuningOptions robust = nominal;
  robust.robust.samples = 1;
  const TuningResult a = Tune(s, nominal), b = Tune(s, robust);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (size_t i = 0; i < a.history.size(); ++i) {
    EXPECT_EQ(a.history[i].values, b.history[i].values);
    EXPECT_EQ(a.history[i].objective, b.history[i].objective);
  }
  EXPECT_EQ(a.best.values, b.best.values);
  EXPECT_EQ(a.best.capture_time, b.best.capture_time);
}

TEST(Tune, ThetaHAndKhOnPaperSimulationCaptureNoLaterThanThePaperWithinTheForceLimit) {
  const Scenario s = PaperSimulationScenario();
  TuningOptions o = ThetaHKh("cobyla", 16);
  o.constraints.max_contact_force = 5.0;  // the paper point peaks at about 3 N
  const TuningResult r = Tune(s, o);
  EXPECT_EQ(r.nominal.outcome, "CAPTURED");
  EXPECT_NEAR(r.nominal.capture_time, kPaperCaptureTime, 5e-3);
  EXPECT_EQ(r.history.front().values, (std::vector<double>{40.0, 10.0}));  // starts there
  EXPECT_EQ(r.best.outcome, "CAPTURED");
  EXPECT_LE(r.best.capture_time, r.nominal.capture_time);
  EXPECT_LE(r.best.capture_time, kPaperCaptureTime + 5e-3);
  EXPECT_LE(r.best.peak_contact_force, 5.0);
  EXPECT_TRUE(r.feasible);
  EXPECT_LE(static_cast<int>(r.history.size()), 16);
  EXPECT_GE(r.best.values[0], 5.0);
  EXPECT_LE(r.best.values[0], 90.0);
  // Re-simulating the tuned values reproduces the reported capture time.
  Scenario tuned = s;
  SetParameter(&tuned, TuningParameter::kThetaH, r.best.values[0]);
  SetParameter(&tuned, TuningParameter::kKh, r.best.values[1]);
  SimulationOptions sim;
  sim.record_samples = false;
  const RunResult check = Simulate(tuned, sim);
  EXPECT_EQ(check.outcome, Outcome::kCaptured);
  EXPECT_DOUBLE_EQ(check.capture_time, r.best.capture_time);
}

TEST(Landscape, HasTheGridShapeAndItsPaperPointEqualsADirectSimulation) {
  const Scenario s = PaperSimulationScenario();
  TuningOptions o;
  const std::vector<LandscapeAxis> axes = {
      {{TuningParameter::kThetaH, 40, 60}, 2}, {{TuningParameter::kKh, 10, 20}, 3}};
  const std::vector<TuningEvaluation> grid = EvaluateLandscape(s, axes, o);
  ASSERT_EQ(grid.size(), 6u);
  const double expected[6][2] = {{40, 10}, {40, 15}, {40, 20}, {60, 10}, {60, 15}, {60, 20}};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(grid[i].index, i);
    EXPECT_EQ(grid[i].values, (std::vector<double>{expected[i][0], expected[i][1]}));
  }
  SimulationOptions sim;
  sim.record_samples = false;
  const RunResult paper = Simulate(s, sim);
  EXPECT_EQ(grid[0].capture_time, paper.capture_time);
  EXPECT_EQ(grid[0].objective, CaptureObjective(paper, s));
  EXPECT_EQ(grid[0].peak_contact_force, paper.peak_contact_force);
}

TEST(Landscape, RobustValuesDoNotDependOnTheThreadCount) {
  const Scenario s = PaperSimulationScenario();
  TuningOptions o;
  o.robust.samples = 2;
  o.robust.spread = {0.1, 0.1, 0.2, 0.1, 0.003};
  const std::vector<LandscapeAxis> axes = {{{TuningParameter::kKh, 8, 12}, 2}};
  o.threads = 1;
  const std::vector<TuningEvaluation> serial = EvaluateLandscape(s, axes, o);
  o.threads = 3;
  const std::vector<TuningEvaluation> parallel = EvaluateLandscape(s, axes, o);
  ASSERT_EQ(serial.size(), 2u);
  ASSERT_EQ(parallel.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(serial[i].objective, parallel[i].objective);
    EXPECT_EQ(serial[i].outcome, parallel[i].outcome);
  }
}

TEST(TuningOptions, RejectBoundsOutsideTheControllersRange) {
  TuningOptions o;
  o.parameters = {{TuningParameter::kThetaH, 0.0, 95.0}};
  EXPECT_NE(o.Validate().find("theta_h"), std::string::npos);
  o.parameters = {{TuningParameter::kKh, 0.5, 20.0}};
  EXPECT_NE(o.Validate().find("k_h"), std::string::npos);
  o.parameters = {DefaultRange(TuningParameter::kKh), DefaultRange(TuningParameter::kKh)};
  EXPECT_NE(o.Validate().find("twice"), std::string::npos);
  EXPECT_THROW(ParseTuningParameter("theta"), std::invalid_argument);
  EXPECT_EQ(ParseTuningParameter("approach_speed"), TuningParameter::kApproachSpeed);
}

}  // namespace
}  // namespace recap::planner
