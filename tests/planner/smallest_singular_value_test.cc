// The singularity check's sigma_min(J_g) (planner/src/smallest_singular_value.h): warm-started
// inverse iteration with two Cholesky certificates, against an SVD, on the paths a run
// gives it: a slowly moving Jacobian, a jump, and the two smallest singular values crossing
// (where the warm start follows the wrong eigenvector and the certificate must catch it).
#include "smallest_singular_value.h"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <random>

namespace recap::planner::internal {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

Eigen::MatrixXd RandomOrthogonal(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
  return Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ();
}

double SvdMin(const Eigen::MatrixXd& J) {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(J).singularValues().minCoeff();
}

// What the certificates guarantee (the header): lambda_min of G = J J^T to 192 eps |G|_F,
// so sigma_min to that over 2 sigma; the SVD's own error on top.
void ExpectSmallest(double got, const Eigen::MatrixXd& J, const char* where, int k) {
  const double want = SvdMin(J);
  const double g = (J * J.transpose()).norm();
  EXPECT_NEAR(got, want, 1e-14 * want + 192 * kEps * g / (2 * want)) << where << " point " << k;
}

TEST(SmallestSingularValue, FollowsASlowlyMovingJacobianWithFewFullSolves) {
  std::mt19937_64 rng(3);
  for (int columns : {6, 9}) {
    const Eigen::MatrixXd A = Eigen::MatrixXd::Random(6, columns);
    const Eigen::MatrixXd B = 0.3 * Eigen::MatrixXd::Random(6, columns);
    SmallestSingularValue sigma;
    const int points = 400;
    for (int k = 0; k < points; ++k) {
      const double t = 0.01 * k;
      const Eigen::MatrixXd J = A + std::sin(t) * B;  // as J_g along a run: smooth
      ExpectSmallest(sigma(J), J, "smooth", k);
    }
    // The fast path decided almost every point: otherwise this test proves nothing of it.
    EXPECT_LE(sigma.full_solves(), points / 20) << columns << " columns";
    EXPECT_GE(sigma.full_solves(), 1);  // the first point
  }
}

TEST(SmallestSingularValue, IsRightWhereTheJacobianJumpsOrTheTwoSmallestCross) {
  std::mt19937_64 rng(4);
  const Eigen::MatrixXd U = RandomOrthogonal(6, rng), V = RandomOrthogonal(6, rng);
  SmallestSingularValue sigma;
  int k = 0;
  // sigma_1 rises through sigma_2 at t = 1 with fixed singular vectors: after the crossing
  // the last point's eigenvector belongs to the second smallest, exactly.
  for (; k <= 200; ++k) {
    const double t = 0.01 * k;
    Eigen::VectorXd s(6);
    s << 0.1 + 0.05 * t, 0.2 - 0.05 * t, 1.0, 2.0, 3.0, 4.0;
    const Eigen::MatrixXd J = U * s.asDiagonal() * V.transpose();
    ExpectSmallest(sigma(J), J, "crossing", k);
  }
  // Past a crossing in one step, the singular vectors turned a little: the last point's
  // vector is close to the eigenvector of the second smallest now, and the iteration
  // converges to it (finite, a small residual). Only the certificate tells it is not the
  // smallest.
  {
    SmallestSingularValue past;
    Eigen::VectorXd s(6);
    s << 0.10, 0.20, 1.0, 2.0, 3.0, 4.0;
    const Eigen::MatrixXd Ja = U * s.asDiagonal() * V.transpose();
    ExpectSmallest(past(Ja), Ja, "before the crossing", 0);
    Eigen::MatrixXd turn = Eigen::MatrixXd::Identity(6, 6);
    const double angle = 1e-3;
    turn(0, 0) = turn(1, 1) = std::cos(angle);
    turn(0, 1) = -std::sin(angle);
    turn(1, 0) = std::sin(angle);
    s << 0.25, 0.15, 1.0, 2.0, 3.0, 4.0;
    const Eigen::MatrixXd Jb = U * turn * s.asDiagonal() * V.transpose();
    ExpectSmallest(past(Jb), Jb, "past the crossing", 1);
    EXPECT_EQ(past.full_solves(), 2);  // the certificate failed: the eigensolver decided
  }
  const int before_jump = sigma.full_solves();
  // A jump to an unrelated Jacobian, far smaller: the first certificate fails.
  const Eigen::MatrixXd J = 0.01 * Eigen::MatrixXd::Random(6, 6);
  ExpectSmallest(sigma(J), J, "jump", k);
  EXPECT_EQ(sigma.full_solves(), before_jump + 1);
  // A rank-deficient J (fewer than 6 columns) has sigma_min from J^T J.
  const Eigen::MatrixXd thin = Eigen::MatrixXd::Random(6, 4);
  ExpectSmallest(sigma(thin), thin, "thin", k + 1);
}

}  // namespace
}  // namespace recap::planner::internal
