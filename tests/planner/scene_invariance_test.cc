// What physics says cannot change the outcome (issue 17): a rigid rotation and a translation
// of the whole scene. Planar mechanics is invariant under both, and so must the controller be,
// because it takes its directions in the approach frame (MODEL.md 5.1a), not in Sigma_I.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "recap/common/units.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using testing_support::kDeg;

Eigen::Matrix2d Rotation(double angle) { return Eigen::Rotation2Dd(angle).toRotationMatrix(); }

// The scene rotated by `angle` about the inertial origin, then translated by `shift`. The
// target starts on the tips' line (its start is given relative to the tips), so it follows.
Scenario RigidlyMoved(Scenario s, double angle, const Eigen::Vector2d& shift) {
  const Eigen::Matrix2d R = Rotation(angle);
  s.initial.base_position = R * s.initial.base_position + shift;
  s.initial.base_angle += angle;
  s.initial.target_velocity = R * s.initial.target_velocity;
  s.initial.target_angle += angle;
  return s;
}

struct Moved {
  double angle;
  Eigen::Vector2d shift;
};

// `tol`: the rotated run differs by rounding, amplified by the dynamics; integration error
// bounds how far that can grow (far below 1e-4 s on t_c here).
void ExpectSameRunUpToTheMotion(const Scenario& base, const RunResult& reference,
                                const Moved& m, double tol = 1.0) {
  const Scenario s = RigidlyMoved(base, m.angle, m.shift);
  const RunResult r = Simulate(s);
  const std::string label = "rotated by " + std::to_string(m.angle / kDeg) + " deg";
  ASSERT_EQ(r.outcome, reference.outcome) << label << ": " << r.message;
  if (reference.outcome == Outcome::kCaptured) {
    EXPECT_NEAR(r.capture_time, reference.capture_time, 1e-4 * tol) << label;
  }
  EXPECT_EQ(ImpactSequence(r), ImpactSequence(reference)) << label;
  EXPECT_EQ(r.impacts, reference.impacts) << label;
  EXPECT_NEAR(r.peak_contact_force, reference.peak_contact_force,
              1e-4 * tol * reference.peak_contact_force)
      << label;
  EXPECT_NEAR(r.final_target_spin, reference.final_target_spin, 1e-6 * tol) << label;
  // The trajectories are the reference's, moved: compare the samples on the output grid.
  const Eigen::Matrix2d back = Rotation(-m.angle);
  size_t compared = 0;
  size_t j = 0;
  // Only the grid: the last sample, at the dwell's end (t_c + T_dwell), is off the grid and
  // moves with t_c's own small difference.
  const double dt = 1.0 / base.run.output_rate;
  for (const Sample& a : reference.samples) {
    if (a.at_event || std::abs(a.t / dt - std::round(a.t / dt)) > 1e-6) continue;
    while (j < r.samples.size() && (r.samples[j].at_event || r.samples[j].t < a.t - 1e-9)) ++j;
    if (j == r.samples.size()) break;
    const Sample& b = r.samples[j];
    ASSERT_NEAR(b.t, a.t, 1e-12);
    const Eigen::Vector2d target = back * (b.target.head<2>() - m.shift);
    const Eigen::Vector2d base = back * (b.base.head<2>() - m.shift);
    EXPECT_LT((target - a.target.head<2>()).norm(), 1e-5 * tol) << label << " t = " << a.t;
    EXPECT_LT((base - a.base.head<2>()).norm(), 1e-5 * tol) << label << " t = " << a.t;
    EXPECT_NEAR(b.base.z() - m.angle, a.base.z(), 1e-5 * tol) << label << " t = " << a.t;
    EXPECT_NEAR(b.target_rate, a.target_rate, 1e-6 * tol) << label << " t = " << a.t;
    EXPECT_LT((back * b.target_velocity - a.target_velocity).norm(), 1e-6 * tol)
        << label << " t = " << a.t;
    for (int k = 0; k < 2; ++k) {
      EXPECT_LT((back * (b.tip[k] - m.shift) - a.tip[k]).norm(), 1e-5 * tol)
          << label << " t = " << a.t;
    }
    ++compared;
  }
  EXPECT_GT(compared, 100u) << label;
}

TEST(SceneInvariance, RotatedAndTranslatedPaperSceneCapturesAtTheSameTime) {
  const Scenario base = PaperSimulationScenario();
  const RunResult reference = Simulate(base);
  ASSERT_EQ(reference.outcome, Outcome::kCaptured) << reference.message;
  // Issue 17: at 90 deg the scene used to end ESCAPED after 8 impacts.
  for (const Moved& m : {Moved{90 * kDeg, Eigen::Vector2d::Zero()},
                         Moved{-127 * kDeg, Eigen::Vector2d(1.5, -2.0)},
                         Moved{180 * kDeg, Eigen::Vector2d(-0.3, 4.0)},
                         Moved{0.0, Eigen::Vector2d(10.0, 10.0)}}) {
    ExpectSameRunUpToTheMotion(base, reference, m);
  }
}

// theta_p != 0 turns the aim points off the tips' line: the rotation must carry them along.
// A moving target makes the path prediction (u, u_perp) matter too.
TEST(SceneInvariance, RotationKeepsAnOffAxisAimPointAndAMovingTarget) {
  Scenario base = PaperSimulationScenario();
  base.control.theta_p = 20 * kDeg;
  base.initial.target_velocity = Eigen::Vector2d(0.004, -0.002);
  const RunResult reference = Simulate(base);
  ExpectSameRunUpToTheMotion(base, reference, Moved{63 * kDeg, Eigen::Vector2d(0.7, 0.2)});
}

// Sampled control at 100 Hz, with the measurement grid: the same invariance. This run's t_c
// is far more sensitive to integration error than the continuous one's (at the default
// rtol 1e-8 it is 0.024 s off the converged 43.6710 s, at 1e-10 2.4e-4 s: docs/
// model-notes.md), so the two runs are compared at rtol 1e-10, where their difference is
// rounding amplified, not two integration errors.
TEST(SceneInvariance, RotationKeepsTheSampledControlRun) {
  Scenario base = PaperSimulationScenario();
  base.sensing.rate_hz = 100.0;
  base.integrator.rtol = 1e-10;
  base.integrator.atol = 1e-12;
  const RunResult reference = Simulate(base);
  ExpectSameRunUpToTheMotion(base, reference, Moved{-45 * kDeg, Eigen::Vector2d(0.0, 1.0)});
}

}  // namespace
}  // namespace recap::planner
