// A SUNDIALS direct linear solver for the small dense systems of CVODE's Newton iteration:
// LU with partial pivoting, in place in the SUNDenseMatrix (column-major), as SUNDIALS' own
// dense solver does it, but compiled here.
//
// Why not SUNDIALS' dense solver: Debian 12 builds libsundials without optimisation. Why not
// Eigen's PartialPivLU: for a matrix whose size is known only at run time it blocks in
// panels of 8 and packs them for its matrix-product kernel, which on the 27 unknowns of a
// capture run cost about 53 k instructions per factorisation and 5.6 k per solve; the
// unblocked loops below take about a fifth of that (docs/performance-history.md). Setup and solve
// allocate nothing.
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

#include <span>
#include <utility>

namespace recap::integrators::internal {

// Returns nullptr on failure. Free with SUNLinSolFree. `kinematic_pairs` (i, j): rows of the
// Newton matrix I - gamma J whose only off-diagonal entry is at column j, because f_i = x_j
// (OdeSystem::KinematicPairs); they are eliminated before the factorisation (the .cc says
// how). Every i distinct, no j among the i, all below `size`.
// With pairs, a Schur complement of 10, 12, ..., 22 unknowns (the capture ODE's for 2 to 8
// joints) is factorised and solved by kernels compiled for its size: the same operations
// in the same order, so the same bits; `fixed_size_kernels` false runs the general loops
// (for the tests that compare the two).
SUNLinearSolver MakeSmallDenseSolver(int size, SUNContext context,
                                     std::span<const std::pair<int, int>> kinematic_pairs = {},
                                     bool fixed_size_kernels = true);

// The factorisation itself, on an n x n column-major array: P A = L U in place (L unit
// lower, U upper), pivots[k] the row swapped with row k at step k, inverse_pivots[k] = 1 / U_kk
// (the solve multiplies by it). Returns 0, or k + 1 if the k-th pivot is exactly zero (the
// factorisation stops there, as SUNDIALS' does).
int FactorInPlace(int n, double* a, std::span<int> pivots, std::span<double> inverse_pivots);
// Solves A x = b with FactorInPlace's factors; b is overwritten with x.
void SolveInPlace(int n, const double* lu, std::span<const int> pivots,
                  std::span<const double> inverse_pivots, double* b);

}  // namespace recap::integrators::internal
