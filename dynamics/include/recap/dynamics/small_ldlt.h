// Small fixed-size L D L^T factorisation and solves of symmetric positive definite systems,
// for any scalar (doubles and the Jacobian's Jets): the mass matrix's solve by arms
// (system.h), the momentum formulation's base velocity (planner/src/capture_ode.cc) and the
// controller's damped least squares (planner/controller.h).
//
// L D L^T rather than Cholesky's L L^T, and 1 / d_j kept: no square roots, and one division
// a column, every other step a multiplication. These factorisations and solves are chains of
// dependent steps, thousands of times a run, and a square root's or a division's latency is
// several multiplications' (docs/performance-history.md, tenth session). Without pivoting: on a
// positive definite matrix L D L^T is as stable as Cholesky.
#pragma once

#include <Eigen/Core>
#include <limits>

namespace recap::dynamics {

// A = L D L^T in place: L (unit lower) below the diagonal, d_j on it, 1 / d_j in
// `inverse_diagonal`; the upper triangle is not read. A pivot d_j <= 0 (A not positive
// definite) gets a NaN reciprocal, so that every solve with it is NaN.
template <typename S, int N>
void LdltInPlace(Eigen::Matrix<S, N, N>& a, Eigen::Matrix<S, N, 1>& inverse_diagonal) {
  Eigen::Matrix<S, N, 1> scaled;  // row j of L times D, for the columns left of j
  for (int j = 0; j < N; ++j) {
    for (int k = 0; k < j; ++k) scaled(k) = a(j, k) * a(k, k);
    S d = a(j, j);
    for (int k = 0; k < j; ++k) d -= a(j, k) * scaled(k);
    a(j, j) = d;
    inverse_diagonal(j) = d > S(0) ? S(1.0) / d : S(std::numeric_limits<double>::quiet_NaN());
    for (int i = j + 1; i < N; ++i) {
      S s = a(i, j);
      for (int k = 0; k < j; ++k) s -= a(i, k) * scaled(k);
      a(i, j) = s * inverse_diagonal(j);
    }
  }
}
// B <- L^-1 B for L D L^T's unit lower factor.
template <typename S, int N, int M>
void UnitLowerSolveInPlace(const Eigen::Matrix<S, N, N>& l, Eigen::Matrix<S, N, M>& b) {
  for (int c = 0; c < M; ++c)
    for (int i = 1; i < N; ++i)
      for (int k = 0; k < i; ++k) b(i, c) -= l(i, k) * b(k, c);
}
// b <- L^-T b.
template <typename S, int N>
void UnitUpperSolveInPlace(const Eigen::Matrix<S, N, N>& l, Eigen::Matrix<S, N, 1>& b) {
  for (int i = N - 2; i >= 0; --i)
    for (int k = i + 1; k < N; ++k) b(i) -= l(k, i) * b(k);
}
// b <- A^-1 b with LdltInPlace's factors.
template <typename S, int N>
void LdltSolveInPlace(const Eigen::Matrix<S, N, N>& l,
                      const Eigen::Matrix<S, N, 1>& inverse_diagonal,
                      Eigen::Matrix<S, N, 1>& b) {
  UnitLowerSolveInPlace(l, b);
  b = b.cwiseProduct(inverse_diagonal);
  UnitUpperSolveInPlace(l, b);
}

}  // namespace recap::dynamics
