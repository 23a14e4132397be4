// Kinematics against finite differences and MODEL.md's angle convention.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "recap/common/units.h"
#include "recap/dynamics/kinematics.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using testing::RandomRobot;
using testing::RandomVector;

constexpr double kDeg = common::kDegToRad;

TEST(Kinematics, PaperAnglesPointBothLastLinksAtTheTarget) {
  const Model m = PaperSimulationModel();
  const auto angles = PaperSimulationJointAngles();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.robot.Dof());
  for (int j = 0; j < 3; ++j) {
    q(3 + j) = angles[0][j];
    q(6 + j) = angles[1][j];
  }
  RobotData<double> d(m.robot);
  ForwardKinematics(m.robot, q, Eigen::VectorXd::Zero(9), d);
  // MODEL.md 2: link 3 of arm 1 along +x, of arm 2 along -x.
  EXPECT_NEAR(std::cos(d.link_angle[0][2]), 1.0, 1e-12);
  EXPECT_NEAR(std::cos(d.link_angle[1][2]), -1.0, 1e-12);
  // With all joint angles zero a link points along the base's forward axis (+y at theta0 = 0).
  ForwardKinematics(m.robot, Eigen::VectorXd::Zero(9), Eigen::VectorXd::Zero(9), d);
  EXPECT_NEAR(d.link_angle[0][0], 90 * kDeg, 1e-12);
  EXPECT_NEAR(d.tip_position[0].x(), -0.5, 1e-12);
  EXPECT_NEAR(d.tip_position[0].y(), 0.5 + 0.6 + 0.5 + 0.25, 1e-12);
  // The tips of the paper's pose are mirror images, on a line parallel to x.
  ForwardKinematics(m.robot, q, Eigen::VectorXd::Zero(9), d);
  EXPECT_NEAR(d.tip_position[0].x(), -d.tip_position[1].x(), 1e-12);
  EXPECT_NEAR(d.tip_position[0].y(), d.tip_position[1].y(), 1e-12);
}

TEST(Kinematics, BaseRotationRotatesEveryPointAboutTheBaseCentre) {
  std::mt19937_64 rng(3);
  const Robot r = RandomRobot(3, 4, rng);
  Eigen::VectorXd q = RandomVector(r.Dof(), 1.0, rng);
  q.head<2>().setZero();
  RobotData<double> a(r), b(r);
  ForwardKinematics(r, q, Eigen::VectorXd::Zero(r.Dof()), a);
  q(2) += 0.4;
  ForwardKinematics(r, q, Eigen::VectorXd::Zero(r.Dof()), b);
  const Eigen::Rotation2Dd rot(0.4);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT((b.tip_position[k] - rot * a.tip_position[k]).norm(), 1e-12);
  }
}

// Finite-difference velocity of a point fixed to a body: move q along qd.
struct KinematicsCase {
  int n0, n1;
};

class JacobianTest : public ::testing::TestWithParam<KinematicsCase> {};

TEST_P(JacobianTest, PointJacobiansMatchFiniteDifferencesOfPositions) {
  std::mt19937_64 rng(17 + GetParam().n0);
  const Robot r = RandomRobot(GetParam().n0, GetParam().n1, rng);
  const int n = r.Dof();
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = RandomVector(n, 2.0, rng);
    const Eigen::VectorXd qd = RandomVector(n, 1.0, rng);
    RobotData<double> d(r), dp(r), dm(r);
    ForwardKinematics(r, q, qd, d);
    const double h = 1e-6;
    for (int k = 0; k < 2; ++k) {
      for (int j = 0; j < r.NumLinks(k); ++j) {
        const BodyId body{k, j};
        // A point fixed to the link, given in the link frame: along and across the link.
        const Eigen::Vector2d local(0.3 * r.arms[k].links[j].length, 0.07);
        auto world = [&](const RobotData<double>& dd) {
          const Eigen::Rotation2Dd rot(dd.link_angle[k][j]);
          return Eigen::Vector2d(dd.joint_position[k][j] + rot * local);
        };
        Mat2N<double> J(2, n);
        PointJacobian(r, d, body, world(d), J);
        for (int i = 0; i < n; ++i) {
          Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
          e(i) = h;
          ForwardKinematics(r, q + e, qd, dp);
          ForwardKinematics(r, q - e, qd, dm);
          const Eigen::Vector2d fd = (world(dp) - world(dm)) / (2 * h);
          EXPECT_LT((J.col(i) - fd).norm(), 1e-8) << "arm " << k << " link " << j << " col " << i;
        }
        // The recursive velocity agrees with J qd, for the point, the centre of mass and the tip.
        EXPECT_LT((PointVelocity(d, body, world(d)) - J * qd).norm(), 1e-12);
        PointJacobian(r, d, body, d.com_position[k][j], J);
        EXPECT_LT((d.com_velocity[k][j] - J * qd).norm(), 1e-12);
        // Angular Jacobian: d(psi)/dq.
        VecN<double> Jw(n);
        AngularJacobian<double>(r, body, Jw);
        EXPECT_NEAR(Jw.dot(qd), d.link_rate[k][j], 1e-12);
      }
      Mat2N<double> J_tip(2, n);
      PointJacobian(r, d, LastLink(r, k), d.tip_position[k], J_tip);
      EXPECT_LT((d.tip_velocity[k] - J_tip * qd).norm(), 1e-12);
    }
  }
}

TEST_P(JacobianTest, BiasAccelerationIsJdotTimesQdot) {
  std::mt19937_64 rng(29 + GetParam().n1);
  const Robot r = RandomRobot(GetParam().n0, GetParam().n1, rng);
  const int n = r.Dof();
  const Eigen::VectorXd q = RandomVector(n, 2.0, rng);
  const Eigen::VectorXd qd = RandomVector(n, 1.0, rng);
  const double h = 1e-6;
  RobotData<double> d(r), dp(r), dm(r);
  ForwardKinematics(r, q, qd, d);
  ForwardKinematics(r, Eigen::VectorXd(q + h * qd), qd, dp);
  ForwardKinematics(r, Eigen::VectorXd(q - h * qd), qd, dm);
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < r.NumLinks(k); ++j) {
      // d/dt of the com velocity along the motion with qdd = 0.
      const Eigen::Vector2d fd = (dp.com_velocity[k][j] - dm.com_velocity[k][j]) / (2 * h);
      const Eigen::Vector2d bias = PointBiasAcceleration(d, BodyId{k, j}, d.com_position[k][j]);
      EXPECT_LT((bias - fd).norm(), 1e-7);
    }
    const Eigen::Vector2d fd_tip = (dp.tip_velocity[k] - dm.tip_velocity[k]) / (2 * h);
    EXPECT_LT((d.joint_bias[k][r.NumLinks(k)] - fd_tip).norm(), 1e-7);
  }
}

// The momentum formulation finds the base velocity from H(q), then needs the velocities at
// the same q: UpdateVelocities gives ForwardKinematics' numbers to the last bit, whatever
// velocities the positions were computed with, and after ForwardPositions alone, whatever
// point the data held before (so no velocity is computed outside UpdateVelocities).
TEST_P(JacobianTest, UpdatedVelocitiesAreForwardKinematicsToTheLastBit) {
  std::mt19937_64 rng(29 + GetParam().n0);
  const Robot r = RandomRobot(GetParam().n0, GetParam().n1, rng);
  const int n = r.Dof();
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = RandomVector(n, 2.0, rng);
    const Eigen::VectorXd qd_first = RandomVector(n, 1.0, rng);
    const Eigen::VectorXd qd = RandomVector(n, 1.0, rng);
    RobotData<double> fresh(r), updated(r), positions_first(r);
    ForwardKinematics(r, q, qd, fresh);
    ForwardKinematics(r, q, qd_first, updated);
    UpdateVelocities(r, qd, updated);
    ForwardKinematics(r, RandomVector(n, 2.0, rng), qd_first, positions_first);  // another point
    ForwardPositions(r, q, positions_first);
    UpdateVelocities(r, qd, positions_first);
    for (const RobotData<double>* other : {&updated, &positions_first}) {
      EXPECT_EQ(other->q, fresh.q);
      EXPECT_EQ(other->base_position, fresh.base_position);
      EXPECT_EQ(other->base_angle, fresh.base_angle);
      for (int k = 0; k < kNumArms; ++k) {
        EXPECT_EQ(other->tip_position[k], fresh.tip_position[k]);
        EXPECT_EQ(other->tip_velocity[k], fresh.tip_velocity[k]);
        EXPECT_EQ(other->mount_lever[k], fresh.mount_lever[k]);
        for (int j = 0; j <= r.NumLinks(k); ++j) {
          EXPECT_EQ(other->joint_position[k][j], fresh.joint_position[k][j]);
          EXPECT_EQ(other->joint_velocity[k][j], fresh.joint_velocity[k][j]);
          EXPECT_EQ(other->joint_bias[k][j], fresh.joint_bias[k][j]);
        }
        for (int j = 0; j < r.NumLinks(k); ++j) {
          EXPECT_EQ(other->link_angle[k][j], fresh.link_angle[k][j]);
          EXPECT_EQ(other->link_direction[k][j], fresh.link_direction[k][j]);
          EXPECT_EQ(other->link_rate[k][j], fresh.link_rate[k][j]);
          EXPECT_EQ(other->com_velocity[k][j], fresh.com_velocity[k][j]);
        }
      }
    }
    EXPECT_EQ(updated.qd, fresh.qd);
    EXPECT_EQ(updated.base_velocity, fresh.base_velocity);
    EXPECT_EQ(updated.base_rate, fresh.base_rate);
    for (int k = 0; k < kNumArms; ++k) {
      EXPECT_EQ(updated.tip_velocity[k], fresh.tip_velocity[k]);
      for (int j = 0; j <= r.NumLinks(k); ++j) {
        EXPECT_EQ(updated.joint_velocity[k][j], fresh.joint_velocity[k][j]) << k << " " << j;
        EXPECT_EQ(updated.joint_bias[k][j], fresh.joint_bias[k][j]) << k << " " << j;
      }
      for (int j = 0; j < r.NumLinks(k); ++j) {
        EXPECT_EQ(updated.link_rate[k][j], fresh.link_rate[k][j]) << k << " " << j;
        EXPECT_EQ(updated.com_velocity[k][j], fresh.com_velocity[k][j]) << k << " " << j;
        EXPECT_EQ(updated.com_position[k][j], fresh.com_position[k][j]) << k << " " << j;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ArmsOf3And5Links, JacobianTest,
                         ::testing::Values(KinematicsCase{3, 3}, KinematicsCase{5, 5},
                                           KinematicsCase{2, 7}));

}  // namespace
}  // namespace recap::dynamics
