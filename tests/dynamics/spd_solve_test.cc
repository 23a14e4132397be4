// SolveSymmetricPositiveDefinite, the solve of H qdd = Q - c in every state derivative:
// against the residual and Eigen's LLT on random SPD matrices of every size the storage
// holds, on robots' own mass matrices, and an indefinite matrix gives no finite answer.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>

#include "recap/dynamics/system.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using testing::RandomRobot;
using testing::RandomVector;

// A = M M^T + n I, condition number of a few hundred at most: the solve's error bound is
// then about 1e-13 relative.
MatN<double> RandomSpd(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd m(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m(i, j) = u(rng);
  return m * m.transpose() + n * Eigen::MatrixXd::Identity(n, n);
}

TEST(SpdSolve, SolvesRandomSystemsOfEverySizeLikeEigensLlt) {
  std::mt19937_64 rng(17);
  for (int n = 1; n <= kMaxDof; ++n) {
    SCOPED_TRACE(n);
    const MatN<double> a = RandomSpd(n, rng);
    const VecN<double> b = RandomVector(n, 1.0, rng);
    MatN<double> factor;
    VecN<double> x = b;
    SolveSymmetricPositiveDefinite(a, factor, x);
    EXPECT_LT((a * x - b).norm(), 1e-13 * a.norm() * x.norm());
    EXPECT_LT((x - a.llt().solve(b)).norm(), 1e-13 * x.norm());
    // The factor is L of A = L L^T in the lower triangle.
    const MatN<double> l = factor.triangularView<Eigen::Lower>();
    EXPECT_LT((l * l.transpose() - a).norm(), 1e-13 * a.norm());
  }
}

TEST(SpdSolve, ReadsOnlyTheLowerTriangle) {
  std::mt19937_64 rng(5);
  const MatN<double> a = RandomSpd(9, rng);
  MatN<double> garbage_above = a;
  garbage_above.triangularView<Eigen::StrictlyUpper>().setConstant(1e6);
  const VecN<double> b = RandomVector(9, 1.0, rng);
  MatN<double> f1, f2;
  VecN<double> x1 = b, x2 = b;
  SolveSymmetricPositiveDefinite(a, f1, x1);
  SolveSymmetricPositiveDefinite(garbage_above, f2, x2);
  EXPECT_EQ(x1, x2);
}

TEST(SpdSolve, SolvesTheMassMatrixOfRobotsWithUnequalArms) {
  std::mt19937_64 rng(3);
  for (const auto& [first, second] : {std::pair{3, 3}, std::pair{1, 4}, std::pair{7, 2}}) {
    const Robot r = RandomRobot(first, second, rng);
    RobotData<double> d(r);
    ForwardKinematics(r, RandomVector(r.Dof(), 3.0, rng), RandomVector(r.Dof(), 1.0, rng), d);
    ComputeMassMatrix(r, d);
    const VecN<double> b = RandomVector(r.Dof(), 10.0, rng);
    MatN<double> factor;
    VecN<double> x = b;
    SolveSymmetricPositiveDefinite(d.mass_matrix, factor, x);
    EXPECT_LT((d.mass_matrix * x - b).norm(), 1e-11 * b.norm()) << first << " + " << second;
  }
}

TEST(SpdSolve, AnIndefiniteMatrixGivesNoFiniteSolution) {
  MatN<double> a(2, 2);
  a << 1.0, 2.0, 2.0, 1.0;  // eigenvalues 3 and -1
  MatN<double> factor;
  VecN<double> x(2);
  x << 1.0, 1.0;
  SolveSymmetricPositiveDefinite(a, factor, x);
  EXPECT_FALSE(std::isfinite(x(0)) && std::isfinite(x(1)));
}

}  // namespace
}  // namespace recap::dynamics
