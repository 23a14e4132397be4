// The paper's experiment (Section 5, MODEL.md 7.2) with the calibrated test-bed values of
// scenarios/paper-experiment.toml: what Section 5 reports, not numbers copied from a run.
//   - the chaser captures the target;
//   - "the target angular velocity was damped at each impact" (every impact while it spins
//     faster than 1 deg/s; then only a residual below it) and "after t = 6 [s], the
//     target angular velocity was suppressed by the frictional effect";
//   - the change of the target's linear velocity per impact is "relatively small", smaller
//     than in the simulation of Section 4;
//   - momentum is conserved (a free-floating test bed).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using testing_support::kDeg;

const RunResult& ExperimentRun() { return testing_support::SharedRun<PaperExperimentScenario>(); }

TEST(PaperExperiment, TheFileIsTheCalibratedTestBed) {
  const Scenario s =
      ScenarioDocument::FromFile(testing_support::SourcePath("scenarios/paper-experiment.toml"))
          .Build();
  // The paper's control values and 100 Hz feedback, MODEL.md 7.2's assumed test bed.
  EXPECT_EQ(s.sensing.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(s.control.theta_h, 60 * kDeg);
  EXPECT_EQ(s.control.k_h, 6.0);
  EXPECT_EQ(s.control.kd, 1.5);
  EXPECT_EQ(s.model.contact.friction, 0.5);
  EXPECT_EQ(s.model.target.mass, 2.0);
}

TEST(PaperExperiment, ChaserCapturesTheTarget) {
  const RunResult& r = ExperimentRun();
  ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
  // Impacts alternate between the arms before the squeeze (Section 5, Figure 13).
  std::vector<int> arms;
  for (const ImpactRecord& e : r.impact_log)
    if (e.SeenByController()) arms.push_back(e.arm);
  ASSERT_GE(arms.size(), 6u);
  for (size_t i = 1; i < 6; ++i) EXPECT_NE(arms[i], arms[i - 1]) << "impact " << i;
}

TEST(PaperExperiment, SpinFallsAtEveryImpactAndStaysBelowTwoDegreesPerSecondBeforeSevenSeconds) {
  const RunResult& r = ExperimentRun();
  ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
  // Every impact of a spinning target takes spin away; once friction has suppressed it
  // (below 1 deg/s) the squeeze may leave a residual of either sign that stays below 1 deg/s.
  int damping_impacts = 0;
  for (const ImpactRecord& e : r.impact_log) {
    if (!std::isfinite(e.release)) continue;  // still pressing at capture
    if (std::abs(e.spin_before) >= 1 * kDeg) {
      ++damping_impacts;
      EXPECT_LT(std::abs(e.spin_after), std::abs(e.spin_before)) << "impact at " << e.onset;
    } else {
      EXPECT_LT(std::abs(e.spin_after), 1 * kDeg) << "impact at " << e.onset;
    }
  }
  EXPECT_GE(damping_impacts, 3);
  // From some time before 7 s on, |omega_t| < 2 deg/s at every sample to the end.
  double last_fast = 0.0;
  for (const Sample& p : r.samples)
    if (std::abs(p.target_rate) >= 2 * kDeg) last_fast = p.t;
  EXPECT_LT(last_fast, 7.0);
  EXPECT_GT(last_fast, 1.0);  // it did spin at first (10 deg/s)
}

// The median relative change of the target's speed per impact, over the impacts after the
// first (which starts from rest) that end before the run does.
double MedianSpeedChangePerImpact(const RunResult& r) {
  std::vector<double> changes;
  for (size_t i = 1; i < r.impact_log.size(); ++i) {
    const ImpactRecord& e = r.impact_log[i];
    if (!std::isfinite(e.release) || !e.SeenByController()) continue;
    const double before = e.velocity_before.norm(), after = e.velocity_after.norm();
    if (before > 0.0) changes.push_back(std::abs(after - before) / before);
  }
  std::sort(changes.begin(), changes.end());
  return changes.empty() ? NAN : changes[changes.size() / 2];
}

TEST(PaperExperiment, LinearSpeedChangesLessPerImpactThanInTheSimulation) {
  const RunResult simulation = Simulate(PaperSimulationScenario());
  const double experiment = MedianSpeedChangePerImpact(ExperimentRun());
  const double paper = MedianSpeedChangePerImpact(simulation);
  ASSERT_TRUE(std::isfinite(experiment) && std::isfinite(paper));
  EXPECT_LT(experiment, paper);
}

TEST(PaperExperiment, MomentumIsConserved) {
  const RunResult& r = ExperimentRun();
  EXPECT_LT(r.momentum_drift_linear, 1e-10);
  EXPECT_LT(r.momentum_drift_angular, 1e-10);
}

// Section 5's "gentle" capture: forces of a fraction of a newton on a 2 kg target, the 5 N m
// servos far from their limit.
TEST(PaperExperiment, CaptureIsGentle) {
  const RunResult& r = ExperimentRun();
  const Scenario s = PaperExperimentScenario();
  EXPECT_LT(r.peak_contact_force, 2.0);
  EXPECT_LT(r.peak_joint_torque, 0.5 * s.control.tau_max);
}

}  // namespace
}  // namespace recap::planner
