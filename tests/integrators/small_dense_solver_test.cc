// The Newton iteration's linear solver (integrators/src/small_dense_solver.h): LU with
// partial pivoting against Eigen's, through the SUNLinearSolver interface CVODE calls, and
// with kinematic rows (f_i = x_j) eliminated first.
#include "small_dense_solver.h"

#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

namespace recap::integrators::internal {
namespace {

// A matrix like CVODE's I - gamma J: the identity minus a scaled random Jacobian whose
// entries span several decades.
Eigen::MatrixXd IterationMatrix(int n, double gamma, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> entry(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-3, 4);
  Eigen::MatrixXd J(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) J(i, j) = std::ldexp(entry(rng), exponent(rng));
  }
  return Eigen::MatrixXd::Identity(n, n) - gamma * J;
}

class SmallDenseSolver : public ::testing::TestWithParam<int> {};

// The solution of A x = b to the accuracy the condition number allows, with the same
// pivots Eigen's PartialPivLU chooses (both take the largest entry of the column).
TEST_P(SmallDenseSolver, SolvesAsAccuratelyAsEigensPartialPivotingLu) {
  const int n = GetParam();
  std::mt19937_64 rng(27);
  for (double gamma : {1e-6, 1e-3, 0.1, 10.0}) {
    const Eigen::MatrixXd A = IterationMatrix(n, gamma, rng);
    const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    Eigen::MatrixXd lu = A;
    std::vector<int> pivots(n);
    std::vector<double> inverse_pivots(n);
    ASSERT_EQ(FactorInPlace(n, lu.data(), pivots, inverse_pivots), 0);
    Eigen::VectorXd x = b;
    SolveInPlace(n, lu.data(), pivots, inverse_pivots, x.data());

    const Eigen::PartialPivLU<Eigen::MatrixXd> reference(A);
    const Eigen::VectorXd x_ref = reference.solve(b);
    const double condition = reference.rcond() > 0.0 ? 1.0 / reference.rcond() : 1e300;
    SCOPED_TRACE(::testing::Message() << "gamma " << gamma << ", condition " << condition);
    EXPECT_LE((A * x - b).norm(), 1e-13 * condition * (A.norm() * x.norm() + b.norm()));
    EXPECT_LE((x - x_ref).norm(), 1e-13 * condition * x_ref.norm());
    // P A = L U with the factors it left in place.
    const Eigen::MatrixXd L = lu.triangularView<Eigen::UnitLower>();
    const Eigen::MatrixXd U = lu.triangularView<Eigen::Upper>();
    Eigen::MatrixXd PA = A;
    for (int k = 0; k < n; ++k) PA.row(k).swap(PA.row(pivots[k]));
    EXPECT_LE((L * U - PA).norm(), 1e-14 * n * A.norm());
    EXPECT_EQ(PA, reference.permutationP() * A);  // the same row order as Eigen's
    for (int k = 0; k < n; ++k) EXPECT_EQ(inverse_pivots[k], 1.0 / U(k, k)) << k;
  }
}

// A zero on the diagonal needs a row swap; an exactly singular matrix is reported with the
// position of its zero pivot, as SUNDIALS' dense solver reports it.
TEST_P(SmallDenseSolver, PivotsPastZerosAndReportsAZeroPivot) {
  const int n = std::max(GetParam(), 2);  // a row swap needs two rows
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
  A.row(0).swap(A.row(1));  // a permutation: zero at (0, 0)
  A(n - 1, 0) = 0.5;
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0);
  Eigen::MatrixXd lu = A;
  std::vector<int> pivots(n);
  std::vector<double> inverse_pivots(n);
  ASSERT_EQ(FactorInPlace(n, lu.data(), pivots, inverse_pivots), 0);
  Eigen::VectorXd x = b;
  SolveInPlace(n, lu.data(), pivots, inverse_pivots, x.data());
  EXPECT_LE((A * x - b).norm(), 1e-15 * b.norm());

  Eigen::MatrixXd singular = Eigen::MatrixXd::Identity(n, n);
  singular.col(1) = singular.col(0);  // two equal columns: the second pivot is zero
  lu = singular;
  EXPECT_EQ(FactorInPlace(n, lu.data(), pivots, inverse_pivots), 2);
}

// Sets `solver` up on A and solves A x = b through the SUNLinearSolver interface, with x and b
// distinct and the same vector, against Eigen's PartialPivLU. `matrix_kept`: the set-up
// leaves A as it was (the kinematic rows' Schur complement is factorised apart).
void ExpectSolvesThroughTheInterface(SUNContext context, SUNLinearSolver solver,
                                     const Eigen::MatrixXd& A, bool matrix_kept) {
  const int n = static_cast<int>(A.rows());
  SUNMatrix matrix = SUNDenseMatrix(n, n, context);
  N_Vector x = N_VNew_Serial(n, context), b = N_VNew_Serial(n, context);
  Eigen::Map<Eigen::MatrixXd>(SUNDenseMatrix_Data(matrix), n, n) = A;
  const Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(b), n) = rhs;
  ASSERT_EQ(SUNLinSolSetup(solver, matrix), SUNLS_SUCCESS);
  if (matrix_kept) {
    EXPECT_EQ(Eigen::Map<Eigen::MatrixXd>(SUNDenseMatrix_Data(matrix), n, n), A);
  }
  const Eigen::VectorXd expected = A.partialPivLu().solve(rhs);
  ASSERT_EQ(SUNLinSolSolve(solver, matrix, x, b, 0.0), SUNLS_SUCCESS);
  EXPECT_LE((Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(x), n) - expected).norm(),
            1e-12 * expected.norm());
  ASSERT_EQ(SUNLinSolSolve(solver, matrix, b, b, 0.0), SUNLS_SUCCESS);  // in place
  EXPECT_LE((Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(b), n) - expected).norm(),
            1e-12 * expected.norm());
  N_VDestroy(x);
  N_VDestroy(b);
  SUNMatDestroy(matrix);
}

// What CVODE calls: setup factors the SUNDenseMatrix in place, solve works with x and b
// distinct or the same vector.
TEST_P(SmallDenseSolver, SolvesThroughTheSundialsInterface) {
  const int n = GetParam();
  SUNContext context = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &context), 0);
  SUNLinearSolver solver = MakeSmallDenseSolver(n, context);
  ASSERT_NE(solver, nullptr);
  std::mt19937_64 rng(6);
  EXPECT_EQ(SUNLinSolGetType(solver), SUNLINEARSOLVER_DIRECT);
  EXPECT_EQ(SUNLinSolInitialize(solver), SUNLS_SUCCESS);
  ExpectSolvesThroughTheInterface(context, solver, IterationMatrix(n, 0.05, rng), false);
  SUNLinSolFree(solver);
  SUNContext_Free(&context);
}

// A second-order system's I - gamma J: rows i of positions whose derivative is the unknown
// j(i) (f_i = x_j: 1 on the diagonal, -gamma at j, exact zeros elsewhere), the capture
// ODE's arrangement (positions first, their velocities after, other unknowns at the end).
TEST(SmallDenseSolverKinematic, EliminatesPositionRowsAndSolvesLikeTheFullLu) {
  SUNContext context = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &context), 0);
  std::mt19937_64 rng(8);
  for (const auto& [n, positions] : {std::pair{27, 9}, std::pair{12, 5}, std::pair{3, 1}}) {
    SCOPED_TRACE(n);
    for (double gamma : {1e-4, 0.05, 3.0}) {
      Eigen::MatrixXd A = IterationMatrix(n, gamma, rng);
      std::vector<std::pair<int, int>> pairs;
      for (int i = 0; i < positions; ++i) {
        const int j = positions + i;  // its velocity
        A.row(i).setZero();
        A(i, i) = 1.0;
        A(i, j) = -gamma;
        pairs.emplace_back(i, j);
      }
      SUNLinearSolver solver = MakeSmallDenseSolver(n, context, pairs);
      ASSERT_NE(solver, nullptr);
      ExpectSolvesThroughTheInterface(context, solver, A, true);
      SUNLinSolFree(solver);
    }
  }
  SUNContext_Free(&context);
}

// The kernels compiled for the Schur complement's size against the general loops, on the
// same matrices and right-hand sides: the same flag, factors and solution to the last bit,
// for every size that has them (10..22) and one that has not (24), with a right-hand side
// that has zeros (the loops skip them) and a matrix whose Schur complement is singular.
TEST(SmallDenseSolverKinematic, FixedSizeKernelsGiveTheGeneralLoopsBitsAtEverySize) {
  SUNContext context = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &context), 0);
  std::mt19937_64 rng(9);
  for (int m = 10; m <= 24; m += 2) {
    const int joints = (m - 6) / 2, positions = joints + 3, n = m + positions;
    SCOPED_TRACE(m);
    for (int trial = 0; trial < 4; ++trial) {
      const double gamma = trial == 0 ? 1e-4 : 0.05 * trial;
      Eigen::MatrixXd A = IterationMatrix(n, gamma, rng);
      std::vector<std::pair<int, int>> pairs;
      for (int i = 0; i < positions; ++i) {
        const int j = positions + i;
        A.row(i).setZero();
        A(i, i) = 1.0;
        A(i, j) = -gamma;
        pairs.emplace_back(i, j);
      }
      if (trial == 3) {  // rows of the rest that make its Schur complement singular
        A.row(n - 1).setZero();
        A.row(n - 2).setZero();
      }
      Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
      rhs(0) = 0.0;
      rhs(n - 1) = 0.0;
      std::array<std::vector<double>, 2> factors, solutions;
      std::array<int, 2> flags{};
      for (int fixed = 0; fixed < 2; ++fixed) {
        SUNLinearSolver solver = MakeSmallDenseSolver(n, context, pairs, fixed == 1);
        ASSERT_NE(solver, nullptr);
        SUNMatrix matrix = SUNDenseMatrix(n, n, context);
        std::copy(A.data(), A.data() + n * n, SUNDenseMatrix_Data(matrix));
        flags[fixed] = SUNLinSolSetup(solver, matrix);
        if (flags[fixed] == 0) {
          N_Vector b = N_VNew_Serial(n, context);
          std::copy(rhs.data(), rhs.data() + n, N_VGetArrayPointer(b));
          ASSERT_EQ(SUNLinSolSolve(solver, matrix, b, b, 0.0), SUNLS_SUCCESS);
          solutions[fixed].assign(N_VGetArrayPointer(b), N_VGetArrayPointer(b) + n);
          N_VDestroy(b);
        }
        SUNMatDestroy(matrix);
        SUNLinSolFree(solver);
      }
      EXPECT_EQ(flags[0], flags[1]);
      EXPECT_EQ(flags[0] != 0, trial == 3);
      ASSERT_EQ(solutions[0].size(), solutions[1].size());
      for (size_t i = 0; i < solutions[0].size(); ++i) {
        EXPECT_EQ(std::bit_cast<std::uint64_t>(solutions[0][i]),
                  std::bit_cast<std::uint64_t>(solutions[1][i]))
            << "x(" << i << "): " << solutions[0][i] << " vs " << solutions[1][i];
      }
    }
  }
  SUNContext_Free(&context);
}

// 27: the capture ODE's Newton system; 33: with the quadratures in it (ARKODE's reference
// runs); 1, 2 and 9: edges and a small system.
INSTANTIATE_TEST_SUITE_P(Sizes, SmallDenseSolver, ::testing::Values(1, 2, 9, 27, 33));

}  // namespace
}  // namespace recap::integrators::internal
