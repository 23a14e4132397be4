// A SUNDIALS dense linear solver backed by Eigen's partial-pivoting LU.
//
// CVODE's Newton iteration solves (I - gamma J) dx = r with the matrix it keeps in a
// SUNDenseMatrix (column-major, like Eigen). SUNDIALS' own dense LU is scalar loops over
// column pointers; Eigen's blocked, vectorised LU factors and solves the 30-odd unknowns
// of a capture run several times faster (docs/performance.md). Storage is allocated once
// for the system size, so setup and solve allocate nothing.
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

namespace recap::integrators::internal {

// Returns nullptr on failure. Free with SUNLinSolFree.
SUNLinearSolver MakeEigenDenseSolver(int size, SUNContext context);

}  // namespace recap::integrators::internal
