#include "small_dense_solver.h"

#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <new>
#include <utility>
#include <vector>

namespace recap::integrators::internal {

// FactorInPlace and SolveInPlace as AVX2 clones where the machine has it (never FMA): the
// same bits, fewer instructions (as compiled_sundials_ops.cc's vector operations).
#define RECAP_SOLVER_CLONES __attribute__((target_clones("avx2", "default")))

RECAP_SOLVER_CLONES int FactorInPlace(int n, double* a, std::span<int> pivots) {
  auto at = [a, n](int i, int j) -> double& { return a[static_cast<std::size_t>(j) * n + i]; };
  for (int k = 0; k < n; ++k) {
    int p = k;
    double largest = std::abs(at(k, k));
    for (int i = k + 1; i < n; ++i) {
      if (std::abs(at(i, k)) > largest) {
        largest = std::abs(at(i, k));
        p = i;
      }
    }
    pivots[k] = p;
    if (largest == 0.0) return k + 1;
    if (p != k) {
      for (int j = 0; j < n; ++j) std::swap(at(k, j), at(p, j));
    }
    double* __restrict column_k = &at(0, k);
    const double inverse = 1.0 / column_k[k];
    for (int i = k + 1; i < n; ++i) column_k[i] *= inverse;
    // The trailing block minus the outer product of L's column and U's row, a column at a
    // time (contiguous: the compiler vectorises the inner loop).
    for (int j = k + 1; j < n; ++j) {
      double* __restrict column_j = &at(0, j);  // never column k
      const double u = column_j[k];
      if (u == 0.0) continue;
      for (int i = k + 1; i < n; ++i) column_j[i] -= column_k[i] * u;
    }
  }
  return 0;
}

RECAP_SOLVER_CLONES void SolveInPlace(int n, const double* __restrict lu,
                                      std::span<const int> pivots, double* __restrict b) {
  for (int k = 0; k < n; ++k) {
    if (pivots[k] != k) std::swap(b[k], b[pivots[k]]);
  }
  for (int k = 0; k < n; ++k) {  // L y = P b, L unit lower
    const double* __restrict column = lu + static_cast<std::size_t>(k) * n;
    const double y = b[k];
    if (y == 0.0) continue;
    for (int i = k + 1; i < n; ++i) b[i] -= column[i] * y;
  }
  for (int k = n - 1; k >= 0; --k) {  // U x = y
    const double* __restrict column = lu + static_cast<std::size_t>(k) * n;
    b[k] /= column[k];
    const double x = b[k];
    for (int i = 0; i < k; ++i) b[i] -= column[i] * x;
  }
}

namespace {

struct Content {
  explicit Content(int n) : pivots(static_cast<std::size_t>(n)) {}
  std::vector<int> pivots;
  int last_flag = 0;
};

Content* Get(SUNLinearSolver s) { return static_cast<Content*>(s->content); }

SUNLinearSolver_Type GetType(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID GetId(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int Initialize(SUNLinearSolver s) {
  Get(s)->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

// CVODE forms I - gamma J afresh in A before every set-up, so A may hold the factors: a zero
// pivot is reported as SUNDIALS' dense solver reports it (a positive flag: CVODE retries
// with a smaller step).
int Setup(SUNLinearSolver s, SUNMatrix a) {
  Content* c = Get(s);
  const int n = static_cast<int>(SUNDenseMatrix_Rows(a));
  c->last_flag = FactorInPlace(n, SUNDenseMatrix_Data(a), c->pivots);
  return c->last_flag;
}

int Solve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  Content* c = Get(s);
  const int n = static_cast<int>(SUNDenseMatrix_Rows(a));
  double* xd = N_VGetArrayPointer(x);
  const double* bd = N_VGetArrayPointer(b);
  if (xd != bd) std::copy(bd, bd + n, xd);
  SolveInPlace(n, SUNDenseMatrix_Data(a), c->pivots, xd);
  c->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

sunindextype LastFlag(SUNLinearSolver s) { return Get(s)->last_flag; }

int Free(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete Get(s);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

SUNLinearSolver MakeSmallDenseSolver(int size, SUNContext context) {
  SUNLinearSolver s = SUNLinSolNewEmpty(context);
  if (s == nullptr) return nullptr;
  s->ops->gettype = GetType;
  s->ops->getid = GetId;
  s->ops->initialize = Initialize;
  s->ops->setup = Setup;
  s->ops->solve = Solve;
  s->ops->lastflag = LastFlag;
  s->ops->free = Free;
  // Plain new (not nothrow) so that a program that replaces operator new/delete, as the
  // allocation tests do, allocates and frees the content with the same pair.
  try {
    s->content = new Content(size);
  } catch (const std::bad_alloc&) {
    SUNLinSolFreeEmpty(s);
    return nullptr;
  }
  return s;
}

}  // namespace recap::integrators::internal
