// Scenes beyond the paper's, each with the outcome physics predicts (issue 17).
#include <gtest/gtest.h>

#include <cmath>

#include "recap/common/units.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using testing_support::kDeg;

// mu = 0: the normal force points through the disc's centre (MODEL.md 4: n = d/|d|, P on
// the surface), so no contact exerts a torque on the target and its spin cannot change, at
// any instant. The capture condition needs |v_s| < v_tol at both contacts, and the slip speed
// of a disc spinning at 10 deg/s against still tips is omega r_t = 0.061 m/s: the run cannot
// end CAPTURED.
TEST(SceneOutcomes, FrictionlessContactNeverChangesTheSpinAndCannotCapture) {
  Scenario s = PaperSimulationScenario();
  s.model.contact.friction = 0.0;
  s.run.t_max = 60.0;
  const RunResult r = Simulate(s);
  EXPECT_NE(r.outcome, Outcome::kCaptured) << r.message;
  EXPECT_NE(r.outcome, Outcome::kFault) << r.message;
  ASSERT_GE(r.impact_log.size(), 2u);  // it was touched
  for (const Sample& p : r.samples) EXPECT_NEAR(p.target_rate, 10 * kDeg, 1e-12) << p.t;
  for (const ImpactRecord& e : r.impact_log) EXPECT_EQ(e.friction_impulse, 0.0);
  EXPECT_LT(r.momentum_drift_linear, 1e-10);
  EXPECT_LT(r.momentum_drift_angular, 1e-10);
}

// A moving target: total momentum P = m_t v_t0 is not zero and must stay exactly that (the
// chaser starts at rest), and the tracking law, which predicts the target's path, captures
// it. After capture chaser and target move and turn together, so the target is not at rest
// relative to the chaser's centre of mass (MODEL.md 6: the criterion is local to the
// contacts). Not every moving target is captured: docs/model-notes.md, "Where the controller
// is known to fail".
TEST(SceneOutcomes, MovingTargetIsCapturedAndKeepsTheMomentumItBrought) {
  for (const Eigen::Vector2d& v : {Eigen::Vector2d(0.0, 0.003), Eigen::Vector2d(-0.004, 0.0)}) {
    Scenario s = PaperSimulationScenario();
    s.initial.target_velocity = v;
    const RunResult r = Simulate(s);
    ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
    for (const Sample& p : r.samples) {
      EXPECT_LT((p.total_momentum - s.model.target.mass * v).norm(), 1e-12) << p.t;
    }
    // The chaser took up momentum: it moves with the target, towards the same side.
    const Sample& last = r.samples.back();
    EXPECT_GT(last.chaser_momentum.dot(v), 0.1 * s.model.target.mass * v.squaredNorm());
    EXPECT_LT(r.momentum_drift_linear, 1e-10);
    EXPECT_LT(r.momentum_drift_angular, 1e-10);
  }
}

// A target twice as heavy as the whole robot (212 kg), with the same shape: each impact
// changes the target's velocity by little and the chaser's by much (momentum exchange goes
// with the inverse masses), and its angular momentum I_t w_t = 4.5 N m s is 8.5 times the
// paper target's against the same friction, so the spin falls but slowly: no capture within
// the 120 s of t_max (10 -> 8.2 deg/s).
TEST(SceneOutcomes, TargetHeavierThanTheRobotMovesLessThanTheChaserRecoils) {
  Scenario s = PaperSimulationScenario();
  const double robot_mass = s.model.robot.TotalMass();
  s.model.target.mass = 2.0 * robot_mass;
  s.model.target.inertia = 0.5 * s.model.target.mass * std::pow(s.model.target.radius, 2);
  const RunResult r = Simulate(s);
  EXPECT_EQ(r.outcome, Outcome::kTimeout) << r.message;
  EXPECT_GT(r.final_target_spin, 0.5 * s.initial.target_spin);
  EXPECT_LT(r.final_target_spin, s.initial.target_spin);
  ASSERT_GE(r.impact_log.size(), 1u);
  // Over the first impact the chaser's momentum (read from its bodies, samples at onset and
  // release) changes by minus the target's, so the target's speed change is
  // m_robot / m_target = 1/2 of the chaser's centre-of-mass speed change.
  const ImpactRecord& first = r.impact_log.front();
  ASSERT_TRUE(std::isfinite(first.release));
  const Sample* at_onset = nullptr;
  const Sample* at_release = nullptr;
  for (const Sample& p : r.samples) {
    if (p.t == first.onset) at_onset = &p;
    if (p.t == first.release) at_release = &p;
  }
  ASSERT_TRUE(at_onset && at_release);
  const Eigen::Vector2d dv_target = at_release->target_velocity - at_onset->target_velocity;
  const Eigen::Vector2d dv_chaser =
      (at_release->chaser_momentum - at_onset->chaser_momentum) / robot_mass;
  EXPECT_GT(dv_target.norm(), 1e-4);
  EXPECT_NEAR(dv_target.norm() / dv_chaser.norm(), 0.5, 1e-6);
  EXPECT_LT((dv_target + 0.5 * dv_chaser).norm(), 1e-6 * dv_target.norm());
  EXPECT_LT(r.momentum_drift_linear, 1e-10);
  EXPECT_LT(r.momentum_drift_angular, 1e-10);
  std::cout << "heavy target: " << HumanSummary(r);
}

}  // namespace
}  // namespace recap::planner
