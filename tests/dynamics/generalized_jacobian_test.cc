// The generalised Jacobian (MODEL.md 5.4): at zero chaser momentum, J_g phi_dot equals the
// tips' velocities obtained with the base velocity that conserves momentum.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <random>

#include "recap/dynamics/dynamics.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using testing::RandomRobot;
using testing::RandomVector;

class GeneralizedJacobianTest : public ::testing::TestWithParam<int> {};

TEST_P(GeneralizedJacobianTest, MapsJointRatesToTipRatesAtZeroMomentum) {
  std::mt19937_64 rng(41 + GetParam());
  const Robot r = RandomRobot(GetParam(), GetParam() + 1, rng);
  const int n = r.NumJoints();
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = RandomVector(r.Dof(), 2.0, rng);
    const Eigen::VectorXd phi_dot = RandomVector(n, 1.0, rng);
    RobotData<double> d(r);
    ForwardKinematics(r, q, Eigen::VectorXd::Zero(r.Dof()), d);
    ComputeMassMatrix(r, d);
    TipJacobians<double> tj;
    ComputeTipJacobians(r, d, tj);
    // Base velocity that makes the chaser's momentum zero: H_b xb + H_bm phi_dot = 0,
    // solved here with a different algorithm (full pivoting LU) from the library's inverse.
    const Eigen::Matrix3d Hb = d.mass_matrix.topLeftCorner<3, 3>();
    const Eigen::Vector3d xb =
        -Hb.fullPivLu().solve(Eigen::Vector3d(d.mass_matrix.topRightCorner(3, n) * phi_dot));
    Eigen::VectorXd qd(r.Dof());
    qd << xb, phi_dot;
    ForwardKinematics(r, q, qd, d);
    EXPECT_LT(LinearMomentum(r, d).norm(), 1e-9);
    EXPECT_NEAR(AngularMomentum(r, d), 0.0, 1e-9);
    const Eigen::Matrix<double, 6, 1> rates = tj.generalized * phi_dot;
    for (int k = 0; k < 2; ++k) {
      EXPECT_LT((rates.segment<2>(3 * k) - d.tip_velocity[k]).norm(), 1e-10);
      EXPECT_NEAR(rates(3 * k + 2), d.link_rate[k][r.NumLinks(k) - 1], 1e-10);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ArmsOf2To5Links, GeneralizedJacobianTest, ::testing::Values(2, 3, 4));

}  // namespace
}  // namespace recap::dynamics
