// SolveSymmetricPositiveDefinite and SolveMassMatrix, the solve of H qdd = Q - c in every
// state derivative: against the residual and Eigen's LLT on random SPD matrices of every size
// the storage holds, on robots' own mass matrices of every arm shape (the arrowhead solve by
// arms), only the lower triangle read, and an indefinite matrix gives no finite answer.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <random>

#include "recap/dynamics/small_ldlt.h"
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

// The small fixed-size L D L^T (small_ldlt.h) of the solve by arms, the base velocity and
// the controller: A = L D L^T with the reciprocals it keeps, and the solve as accurate as
// Eigen's LLT, at every size it is compiled for here and at a condition number of 1e8.
template <int N>
void CheckSmallLdlt(std::mt19937_64& rng, double condition) {
  SCOPED_TRACE(::testing::Message() << "N " << N << ", condition " << condition);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Matrix<double, N, N> m;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) m(i, j) = u(rng);
  // A = Q diag(1 .. 1/condition) Q^T from the orthogonal factor of a random matrix.
  const Eigen::Matrix<double, N, N> q = Eigen::HouseholderQR<Eigen::Matrix<double, N, N>>(m)
                                            .householderQ();
  Eigen::Matrix<double, N, 1> spectrum;
  for (int i = 0; i < N; ++i)
    spectrum(i) = N == 1 ? 1.0 : std::pow(condition, -static_cast<double>(i) / (N - 1));
  const Eigen::Matrix<double, N, N> a = q * spectrum.asDiagonal() * q.transpose();
  Eigen::Matrix<double, N, 1> b;
  for (int i = 0; i < N; ++i) b(i) = u(rng);

  Eigen::Matrix<double, N, N> f = a;
  f.template triangularView<Eigen::StrictlyUpper>().setConstant(1e6);  // never read
  Eigen::Matrix<double, N, 1> inverse_diagonal;
  LdltInPlace(f, inverse_diagonal);
  const Eigen::Matrix<double, N, N> l =
      f.template triangularView<Eigen::StrictlyLower>().toDenseMatrix() +
      Eigen::Matrix<double, N, N>::Identity();
  const Eigen::Matrix<double, N, 1> d = f.diagonal();
  EXPECT_LT((l * d.asDiagonal() * l.transpose() - a).norm(), 1e-13 * condition * a.norm());
  for (int j = 0; j < N; ++j) EXPECT_EQ(inverse_diagonal(j), 1.0 / d(j)) << j;

  Eigen::Matrix<double, N, 1> x = b;
  LdltSolveInPlace(f, inverse_diagonal, x);
  const Eigen::Matrix<double, N, 1> reference = a.llt().solve(b);
  EXPECT_LT((x - reference).norm(), 1e-14 * condition * reference.norm());
  EXPECT_LT((a * x - b).norm(), 1e-14 * condition * (a.norm() * x.norm() + b.norm()));
}

TEST(SmallLdlt, SolvesSymmetricPositiveDefiniteSystemsLikeEigensLlt) {
  std::mt19937_64 rng(41);
  for (double condition : {1.0, 1e3, 1e8}) {
    CheckSmallLdlt<1>(rng, condition);
    CheckSmallLdlt<2>(rng, condition);
    CheckSmallLdlt<3>(rng, condition);
    CheckSmallLdlt<4>(rng, condition);
    CheckSmallLdlt<6>(rng, condition);
  }
}

// An indefinite or singular matrix leaves no finite solution (as Cholesky's square root of
// a negative number would): the simulator then stops with FAULT instead of going on.
TEST(SmallLdlt, AnIndefiniteOrSingularMatrixGivesNoFiniteSolution) {
  Eigen::Matrix3d indefinite;
  indefinite << 2, 1, 0, 1, -1, 0, 0, 0, 1;  // eigenvalues of both signs
  Eigen::Matrix3d singular;
  singular << 1, 1, 0, 1, 1, 0, 0, 0, 1;  // the second pivot is exactly 0
  for (const Eigen::Matrix3d& a : {indefinite, singular}) {
    Eigen::Matrix3d f = a;
    Eigen::Vector3d inverse_diagonal;
    LdltInPlace(f, inverse_diagonal);
    Eigen::Vector3d x(1.0, 2.0, 3.0);
    LdltSolveInPlace(f, inverse_diagonal, x);
    EXPECT_FALSE(x.allFinite()) << x.transpose();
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

// The mass matrix by arms (an arrowhead: the arms' joints do not couple) for every pair of
// arm lengths the model allows (the longer ones by the general Cholesky), against Eigen's
// LLT of the whole matrix.
TEST(MassMatrixSolve, ByArmsEqualsTheWholeCholeskyForEveryArmShape) {
  std::mt19937_64 rng(23);
  for (int first = 1; first <= kMaxLinksPerArm; ++first) {
    for (int second = 1; second <= kMaxLinksPerArm; ++second) {
      SCOPED_TRACE(::testing::Message() << first << " + " << second);
      const Robot r = RandomRobot(first, second, rng);
      RobotData<double> d(r);
      ForwardKinematics(r, RandomVector(r.Dof(), 3.0, rng), RandomVector(r.Dof(), 1.0, rng), d);
      ComputeMassMatrix(r, d);
      // The structure the solve relies on: no coupling between the two arms' joints.
      ASSERT_EQ(d.mass_matrix.block(kBaseDof, kBaseDof + first, first, second).norm(), 0.0);
      const VecN<double> b = RandomVector(r.Dof(), 10.0, rng);
      MatN<double> factor;
      VecN<double> x = b;
      SolveMassMatrix(r, d.mass_matrix, factor, x);
      // By arms up to kArrowheadMaxLinks links (the whole matrix's factor is not formed).
      EXPECT_EQ(factor.size() == 0,
                first <= internal::kArrowheadMaxLinks && second <= internal::kArrowheadMaxLinks);
      const Eigen::MatrixXd h = d.mass_matrix;
      const Eigen::VectorXd expected = h.llt().solve(Eigen::VectorXd(b));
      EXPECT_LT((Eigen::VectorXd(x) - expected).norm(), 1e-12 * expected.norm());
      // Only the lower triangle is read.
      MatN<double> garbage_above = d.mass_matrix;
      garbage_above.triangularView<Eigen::StrictlyUpper>().setConstant(1e6);
      VecN<double> x2 = b;
      SolveMassMatrix(r, garbage_above, factor, x2);
      EXPECT_EQ(x2, x);
      // An indefinite matrix (a negative joint inertia) gives no finite solution.
      MatN<double> indefinite = d.mass_matrix;
      indefinite(kBaseDof + first - 1, kBaseDof + first - 1) = -1.0;
      VecN<double> x3 = b;
      SolveMassMatrix(r, indefinite, factor, x3);
      EXPECT_FALSE(x3.allFinite());
    }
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
