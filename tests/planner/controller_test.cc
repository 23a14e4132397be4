// The capture controller's phases and joint-rate law (MODEL.md 5.2-5.5).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "recap/dynamics/dynamics.h"
#include "recap/dynamics/paper_model.h"
#include "recap/planner/controller.h"

namespace recap::planner {
namespace {

struct Fixture {
  Fixture() : robot(dynamics::PaperSimulationModel().robot), data(robot) {
    q = Eigen::VectorXd::Zero(robot.Dof());
    const auto angles = dynamics::PaperSimulationJointAngles();
    for (int j = 0; j < 3; ++j) {
      q(3 + j) = angles[0][j];
      q(6 + j) = angles[1][j];
    }
    dynamics::ForwardKinematics(robot, q, Eigen::VectorXd::Zero(robot.Dof()), data);
    dynamics::ComputeMassMatrix(robot, data);
  }
  ControllerInput Input(const Eigen::Vector2d& v_t = Eigen::Vector2d::Zero()) const {
    return ControllerInput{&data, Eigen::Vector2d(0.02, data.tip_position[0].y()), v_t};
  }
  // The kinematics when the joints turn at `rates` and the base reacts so that the chaser's
  // momentum stays zero (H_b x_b + H_bm phi_dot = 0).
  dynamics::RobotData<double> Moving(const Eigen::VectorXd& rates) const {
    const Eigen::Matrix3d Hb = data.mass_matrix.topLeftCorner<3, 3>();
    const Eigen::Vector3d xb = -Hb.inverse() * (data.mass_matrix.topRightCorner(3, 6) * rates);
    Eigen::VectorXd qd(9);
    qd << xb, rates;
    dynamics::RobotData<double> d(robot);
    dynamics::ForwardKinematics(robot, q, qd, d);
    return d;
  }
  dynamics::Robot robot;
  Eigen::VectorXd q;
  dynamics::RobotData<double> data;
};

TEST(Controller, ImpactHoldsEveryJoint) {
  Fixture f;
  CaptureController c(f.robot, 0.35, ControlParams{}, Eigen::Vector2d::UnitX());
  ControllerState s;
  s.phase = Phase::kImpact;
  ControllerWorkspace ws;
  Eigen::VectorXd rates = Eigen::VectorXd::Ones(6);
  c.JointRates(s, f.Input(), ws, rates);
  EXPECT_EQ(rates.norm(), 0.0);
}

TEST(Controller, ApproachRatesMoveBothTipsAtTheApproachVelocityWithZeroMomentum) {
  Fixture f;
  ControlParams p;
  CaptureController c(f.robot, 0.35, p, Eigen::Vector2d::UnitX());
  ControllerState s;  // APPROACH
  ControllerWorkspace ws;
  Eigen::VectorXd rates(6);
  c.JointRates(s, f.Input(), ws, rates);
  const dynamics::RobotData<double> d = f.Moving(rates);
  // Damped least squares with lambda_d = 1e-3 is exact to about lambda_d^2 / sigma^2.
  EXPECT_LT((d.tip_velocity[0] - Eigen::Vector2d(0.05, 0)).norm(), 1e-5);
  EXPECT_LT((d.tip_velocity[1] - Eigen::Vector2d(-0.05, 0)).norm(), 1e-5);
  EXPECT_NEAR(d.link_rate[0][2], 0.0, 1e-5);
  EXPECT_NEAR(d.link_rate[1][2], 0.0, 1e-5);
}

// MODEL.md 5.3 written out again here, independently of tracking_law.cc: the velocity the
// tracking tip must get.
Eigen::Vector2d LawVelocity(const Eigen::Vector2d& tip, const Eigen::Vector2d& p_t,
                            const Eigen::Vector2d& v_t, double r_t, double r_e, int sigma,
                            const ControlParams& p) {
  const Eigen::Vector2d x_p =
      p_t + sigma * (r_t + r_e) * Eigen::Vector2d(std::cos(p.theta_p), std::sin(p.theta_p));
  const Eigen::Vector2d u = v_t.normalized();
  const Eigen::Vector2d u_perp(-u.y(), u.x());
  const double nu = (x_p - tip).dot(u_perp) >= 0 ? 1.0 : -1.0;
  const Eigen::Vector2d d = -std::cos(p.theta_h) * u + nu * std::sin(p.theta_h) * u_perp;
  const double lambda = std::abs((x_p - tip).dot(u_perp)) / std::sin(p.theta_h);
  const Eigen::Vector2d q = tip + lambda * d;
  const double speed =
      std::min(p.v_max, p.k_h * lambda / std::max((q - x_p).norm(), p.eta) * v_t.norm());
  return speed * d;
}

// The joint rates the controller commands, applied to the robot through its kinematics with
// the base reacting so that the chaser's momentum stays zero: the tracking tip moves with the
// law's velocity, the other tip stands still, and neither last link turns.
TEST(Controller, TrackingTipMovesWithTheLawThroughTheKinematicsAndTheOtherStandsStill) {
  Fixture f;
  ControlParams p;
  CaptureController c(f.robot, 0.35, p, Eigen::Vector2d::UnitX());
  for (int arm : {0, 1}) {
    ControllerState s;
    s.phase = Phase::kTrack;
    s.tracking_arm = arm;
    ControllerWorkspace ws;
    Eigen::VectorXd rates(6);
    const ControllerInput in = f.Input(Eigen::Vector2d(-0.01, 0.003));
    c.JointRates(s, in, ws, rates);
    const dynamics::RobotData<double> d = f.Moving(rates);
    const Eigen::Vector2d want =
        LawVelocity(f.data.tip_position[arm], in.target_position, in.target_velocity, 0.35,
                    f.robot.arms[arm].tip_radius, arm == 0 ? -1 : 1, p);
    ASSERT_GT(want.norm(), 1e-3);
    EXPECT_LT((d.tip_velocity[arm] - want).norm(), 5e-4 * want.norm()) << "arm " << arm;
    EXPECT_LT(d.tip_velocity[1 - arm].norm(), 5e-4 * want.norm()) << "arm " << arm;
    EXPECT_LT(std::abs(d.link_rate[0][2]), 1e-4);
    EXPECT_LT(std::abs(d.link_rate[1][2]), 1e-4);
  }
}

TEST(Controller, ContactEndingHandsTrackingToTheOtherArm) {
  Fixture f;
  CaptureController c(f.robot, 0.35, ControlParams{}, Eigen::Vector2d::UnitX());
  ControllerState s;
  c.OnContactStart(1, s);
  EXPECT_EQ(s.phase, Phase::kImpact);
  c.OnContactEnd({false, true}, f.Input(Eigen::Vector2d(-0.01, 0)), s);
  EXPECT_EQ(s.phase, Phase::kTrack);
  EXPECT_EQ(s.tracking_arm, 0);
  EXPECT_TRUE(s.predict_path);
  // Both in contact, one opens: both keep holding.
  c.OnContactStart(0, s);
  c.OnContactStart(1, s);
  c.OnContactEnd({true, false}, f.Input(), s);
  EXPECT_EQ(s.phase, Phase::kImpact);
  // Then the other opens: the arm whose contact ended last leaves tracking to arm 0.
  c.OnContactEnd({false, true}, f.Input(Eigen::Vector2d(1e-4, 0)), s);
  EXPECT_EQ(s.phase, Phase::kTrack);
  EXPECT_EQ(s.tracking_arm, 0);
  EXPECT_FALSE(s.predict_path);  // slower than v_min: rule 8
}

TEST(Controller, SimultaneousReleaseGivesTrackingToTheArmAheadOfTheTarget) {
  Fixture f;
  CaptureController c(f.robot, 0.35, ControlParams{}, Eigen::Vector2d::UnitX());
  for (double vx : {0.01, -0.01}) {
    ControllerState s;
    c.OnContactStart(0, s);
    c.OnContactStart(1, s);
    c.OnContactEnd({true, true}, f.Input(Eigen::Vector2d(vx, 0)), s);
    EXPECT_EQ(s.phase, Phase::kTrack);
    // Arm 1 (index 1) is at +x: ahead when the target moves towards +x.
    EXPECT_EQ(s.tracking_arm, vx > 0 ? 1 : 0);
  }
}

// tau = K_p (phi_ref - phi) + K_d (phi_dot_d - phi_dot): the damping term pulls each joint's
// rate towards the commanded one, with K_d's gain, and the sum is clipped.
TEST(Controller, ServoDampsTheRateErrorWithKd) {
  Fixture f;
  ControlParams p;
  CaptureController c(f.robot, 0.35, p, Eigen::Vector2d::UnitX());
  Eigen::VectorXd tau(6);
  const Eigen::VectorXd phi = Eigen::VectorXd::LinSpaced(6, -1.0, 1.0);
  const Eigen::VectorXd rate = Eigen::VectorXd::Constant(6, 0.1);
  const Eigen::VectorXd commanded = Eigen::VectorXd::LinSpaced(6, -0.2, 0.3);
  c.ServoTorques(phi, phi, rate, commanded, tau);  // on its reference: K_d alone
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(tau(i), p.kd * (commanded(i) - rate(i)), 1e-12) << i;
    // A joint slower than commanded is pushed forward, a faster one held back.
    EXPECT_EQ(tau(i) > 0, commanded(i) > rate(i)) << i;
  }
  c.ServoTorques(phi, phi, rate, rate + Eigen::VectorXd::Constant(6, 10.0), tau);
  EXPECT_NEAR(tau.maxCoeff(), p.tau_max, 1e-15);  // K_d 100 x 10 rad/s: clipped at 50 N m
}

TEST(Controller, ServoClipsTorques) {
  Fixture f;
  ControlParams p;
  CaptureController c(f.robot, 0.35, p, Eigen::Vector2d::UnitX());
  Eigen::VectorXd tau(6);
  const Eigen::VectorXd ref = Eigen::VectorXd::Constant(6, 1.0), zero = Eigen::VectorXd::Zero(6);
  c.ServoTorques(ref, zero, zero, zero, tau);
  EXPECT_NEAR(tau.maxCoeff(), p.tau_max, 1e-15);
  c.ServoTorques(Eigen::VectorXd::Constant(6, 0.01), zero, zero, zero, tau);
  EXPECT_NEAR(tau(0), p.kp * 0.01, 1e-12);
}

}  // namespace
}  // namespace recap::planner
