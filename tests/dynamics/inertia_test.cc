// H(q) and c(q, qd) against the kinetic energy computed from body velocities:
// H is the Hessian of T in qd, and c = d/dt(dT/dqd) - dT/dq with qdd = 0.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>
#include <utility>

#include "recap/dynamics/dynamics.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using testing::RandomRobot;
using testing::RandomVector;

double Energy(const Robot& r, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  RobotData<double> d(r);
  ForwardKinematics(r, q, qd, d);
  return KineticEnergy(r, d);
}

// dT/dqd by central differences.
Eigen::VectorXd MomentumFd(const Robot& r, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                           double h) {
  Eigen::VectorXd p(qd.size());
  for (int i = 0; i < qd.size(); ++i) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(qd.size());
    e(i) = h;
    p(i) = (Energy(r, q, qd + e) - Energy(r, q, qd - e)) / (2 * h);
  }
  return p;
}

// A random configuration of r (|q| up to 3, |qd| up to 1) with its kinematics, mass matrix
// and velocity term evaluated (ComputeMassMatrix).
struct Evaluated {
  Eigen::VectorXd q, qd;
  RobotData<double> d;
};

Evaluated EvaluatedAtRandom(const Robot& r, std::mt19937_64& rng) {
  Evaluated e{RandomVector(r.Dof(), 3.0, rng), RandomVector(r.Dof(), 1.0, rng),
              RobotData<double>(r)};
  ForwardKinematics(r, e.q, e.qd, e.d);
  ComputeMassMatrix(r, e.d);
  return e;
}

// Arms of (first, second) links: equal and unequal, down to a single link.
class InertiaTest : public ::testing::TestWithParam<std::pair<int, int>> {
 protected:
  int Seed() const { return 10 * GetParam().first + GetParam().second; }
  Robot MakeRobot(std::mt19937_64& rng) const {
    return RandomRobot(GetParam().first, GetParam().second, rng);
  }
};

TEST_P(InertiaTest, MassMatrixIsSymmetricPositiveDefinite) {
  std::mt19937_64 rng(100 + Seed());
  const Robot r = MakeRobot(rng);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::MatrixXd H = EvaluatedAtRandom(r, rng).d.mass_matrix;
    EXPECT_LT((H - H.transpose()).norm(), 1e-12 * H.norm());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    // The linear-momentum block is the total mass.
    EXPECT_NEAR(H(0, 0), r.TotalMass(), 1e-9);
    EXPECT_NEAR(H(1, 1), r.TotalMass(), 1e-9);
    EXPECT_NEAR(H(0, 1), 0.0, 1e-9);
  }
}

TEST_P(InertiaTest, MassMatrixIsTheHessianOfKineticEnergy) {
  std::mt19937_64 rng(200 + Seed());
  const Robot r = MakeRobot(rng);
  const int n = r.Dof();
  for (int trial = 0; trial < 5; ++trial) {
    const auto [q, qd, d] = EvaluatedAtRandom(r, rng);
    // T is quadratic in qd: central second differences are exact up to round-off.
    const double h = 1e-3;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        Eigen::VectorXd ei = Eigen::VectorXd::Zero(n), ej = Eigen::VectorXd::Zero(n);
        ei(i) = h;
        ej(j) = h;
        const double fd = (Energy(r, q, qd + ei + ej) - Energy(r, q, qd + ei - ej) -
                           Energy(r, q, qd - ei + ej) + Energy(r, q, qd - ei - ej)) /
                          (4 * h * h);
        EXPECT_NEAR(d.mass_matrix(i, j), fd, 1e-6 * (1 + std::abs(fd))) << i << "," << j;
      }
    }
    EXPECT_NEAR(0.5 * qd.dot(d.mass_matrix * qd), KineticEnergy(r, d), 1e-10);
  }
}

TEST_P(InertiaTest, VelocityTermMatchesLagrangianByFiniteDifferences) {
  std::mt19937_64 rng(300 + Seed());
  const Robot r = MakeRobot(rng);
  const int n = r.Dof();
  for (int trial = 0; trial < 5; ++trial) {
    const auto [q, qd, d] = EvaluatedAtRandom(r, rng);
    // With qdd = 0: d/dt (dT/dqd) = (dT/dqd at q + h qd) - (at q - h qd), over 2h.
    const double h = 1e-5;
    const Eigen::VectorXd ddt = (MomentumFd(r, q + h * qd, qd, 1e-3) -
                                 MomentumFd(r, q - h * qd, qd, 1e-3)) / (2 * h);
    Eigen::VectorXd dTdq(n);
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
      e(i) = h;
      dTdq(i) = (Energy(r, q + e, qd) - Energy(r, q - e, qd)) / (2 * h);
    }
    const Eigen::VectorXd expected = ddt - dTdq;
    const Eigen::VectorXd c = d.bias;
    EXPECT_LT((c - expected).norm(), 1e-5 * (1 + expected.norm()))
        << "c = " << c.transpose() << "\nfd = " << expected.transpose();
  }
}

// The capture ODE asks for H alone (with_bias = false): the same matrix, and no stale c.
TEST_P(InertiaTest, MassMatrixWithoutTheVelocityTermIsTheSameMatrix) {
  std::mt19937_64 rng(400 + Seed());
  const Robot r = MakeRobot(rng);
  RobotData<double> d = EvaluatedAtRandom(r, rng).d;
  const Eigen::MatrixXd H = d.mass_matrix;
  ASSERT_GT(d.bias.norm(), 0.0);
  ComputeMassMatrix(r, d, /*with_bias=*/false);
  EXPECT_EQ(d.mass_matrix, H);
  EXPECT_EQ(d.bias.norm(), 0.0);
}

// Arms of 1 to 4 links take a kernel compiled for their length: the general loops' bits.
TEST_P(InertiaTest, MassMatrixOfTheKernelForTheArmsLengthIsTheGeneralLoopsToTheLastBit) {
  std::mt19937_64 rng(500 + Seed());
  const Robot r = MakeRobot(rng);
  RobotData<double> d = EvaluatedAtRandom(r, rng).d;
  Eigen::MatrixXd general = Eigen::MatrixXd::Zero(r.Dof(), r.Dof());
  general(0, 0) = r.base.mass;
  general(1, 1) = r.base.mass;
  general(2, 2) = r.base.inertia;
  for (int k = 0; k < kNumArms; ++k)
    internal::AddArmMass<0>(r.arms[k], d, k, r.JointOffset(k), r.NumLinks(k), general.data(),
                            general.rows());
  for (int i = 0; i < r.Dof(); ++i)
    for (int j = 0; j < r.Dof(); ++j)
      EXPECT_EQ(d.mass_matrix(i, j), general(i, j)) << "H(" << i << ", " << j << ")";
}

INSTANTIATE_TEST_SUITE_P(Arms, InertiaTest,
                         ::testing::Values(std::pair{3, 3}, std::pair{5, 5}, std::pair{1, 4},
                                           std::pair{7, 2}),
                         [](const ::testing::TestParamInfo<std::pair<int, int>>& info) {
                           return "Links" + std::to_string(info.param.first) + "And" +
                                  std::to_string(info.param.second);
                         });

}  // namespace
}  // namespace recap::dynamics
