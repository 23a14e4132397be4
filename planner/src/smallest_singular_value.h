// sigma_min(J_g) at the successive output and event points of a run (MODEL.md 5.5: the
// singularity check), where J_g changes little from one point to the next.
//
//   SmallestSingularValue sigma;
//   for (each point) double s = sigma(J);   // J: 6 x m, m >= 6 (or fewer columns)
//
// A full symmetric eigensolver of G = J J^T costs about 9 k instructions. Here the last
// point's smallest eigenvector v starts an inverse iteration instead, shifted by its
// Rayleigh quotient rho_0 = v^T G v on the new G (v <- (G - rho_0 I)^-1 v: from a close
// start each solve gains several digits), and a Cholesky
// factorisation makes the answer as sure as the eigensolver's: once the residual
// r = G v - rho v is at round-off, G - (rho - delta) I with delta = 2 |r| + 64 eps |G|_F is
// positive definite, so no eigenvalue lies below rho - delta; a Rayleigh quotient is never
// below lambda_min, so rho is lambda_min to within delta (a few hundred eps |G|), whichever
// eigenvector the iteration found. Where the factorisation fails (the iteration found
// another eigenvector: the two smallest crossed, or J jumped) or the iteration has not
// converged in 6 solves, the eigensolver decides. About 4 k instructions a point.
// For J with fewer than 6 columns (rank below 6) sigma_min comes from J^T J's eigensolver.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace recap::planner::internal {

class SmallestSingularValue {
 public:
  template <typename Matrix>
  double operator()(const Matrix& J) {
    if (J.cols() < 6) {
      const Eigen::MatrixXd gram = J.transpose() * J;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram, Eigen::EigenvaluesOnly);
      return std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
    }
    const Mat6 G = J * J.transpose();
    if (lambda_ > 0.0 && Iterate(G)) return std::sqrt(std::max(0.0, lambda_));
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(G);
    ++full_solves_;
    lambda_ = eig.eigenvalues()(0);
    v_ = eig.eigenvectors().col(0);
    return std::sqrt(std::max(0.0, lambda_));
  }
  // How many points the full eigensolver decided (for the tests).
  int full_solves() const { return full_solves_; }

 private:
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  bool Iterate(const Mat6& G) {
    constexpr double kEps = std::numeric_limits<double>::epsilon();
    const double tolerance = 64 * kEps * G.norm();
    Vec6 v = v_;
    // One factorisation at the Rayleigh quotient of the last point's vector: that shift is
    // within (the vector's change)^2 of an eigenvalue, so each solve gains as many digits.
    Mat6 shifted = G;
    shifted.diagonal().array() -= v.dot(G * v);
    const Eigen::PartialPivLU<Mat6> lu(shifted);
    for (int it = 0; it < 6; ++it) {
      v = lu.solve(v);
      const double length = v.norm();
      if (!(length > 0.0) || !std::isfinite(length)) return false;
      v /= length;
      const Vec6 Gv = G * v;
      const double rho = v.dot(Gv);
      const double residual = (Gv - rho * v).norm();
      if (residual > tolerance) continue;
      shifted = G;
      shifted.diagonal().array() -= rho - (2 * residual + tolerance);
      if (Eigen::LLT<Mat6>(shifted).info() != Eigen::Success) return false;
      lambda_ = rho;
      v_ = v;
      return true;
    }
    return false;
  }

  double lambda_ = 0.0;  // the last point's smallest eigenvalue of G (0: none yet)
  Vec6 v_ = Vec6::Zero();
  int full_solves_ = 0;
};

}  // namespace recap::planner::internal
