// The vector and dense-matrix operations CVODE and ARKODE spend their own time in, compiled
// with recap's flags and installed in place of SUNDIALS' serial ones.
//
// Why: Debian 12's SUNDIALS 6.4.1 libraries are built without optimisation (every loop keeps
// its index and pointers on the stack: about 14 instructions per element of N_VLinearSum,
// against 2-3 here), and their vector and matrix loops were a third of paper-simulation's
// instructions (docs/performance-history.md). SUNDIALS dispatches every operation through the
// object's `ops` table and copies that table into each clone, so installing the operations
// on the vectors and the matrix recap creates reaches every vector the solvers clone from
// them. Each operation is SUNDIALS' own formula, special cases included, in the same order of
// operations, so results are bit-identical (test `CompiledSundialsOps.*`).
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_matrix.h>

namespace recap::integrators::internal {

// Installs the compiled operations on a serial vector (N_VNew_Serial or N_VMake_Serial).
void InstallCompiledVectorOps(N_Vector vector);

// Installs the compiled zero, copy, scale-add, scale-add-identity and clone (a clone carries
// them too) on a SUNDenseMatrix.
void InstallCompiledDenseMatrixOps(SUNMatrix matrix);

}  // namespace recap::integrators::internal
