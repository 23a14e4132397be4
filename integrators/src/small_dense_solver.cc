#include "eigen_linear_solver.h"

#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <new>

namespace recap::integrators::internal {
namespace {

struct Content {
  explicit Content(int n) : lu(n), permuted(n) {}
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd permuted;  // P b, kept so that solving allocates nothing
  int last_flag = 0;
};

Content* Get(SUNLinearSolver s) { return static_cast<Content*>(s->content); }

SUNLinearSolver_Type GetType(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID GetId(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int Initialize(SUNLinearSolver s) {
  Get(s)->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

int Setup(SUNLinearSolver s, SUNMatrix a) {
  const auto n = static_cast<Eigen::Index>(SUNDenseMatrix_Rows(a));
  const Eigen::Map<const Eigen::MatrixXd> matrix(SUNDenseMatrix_Data(a), n, n);
  Content* c = Get(s);
  c->lu.compute(matrix);
  // A zero pivot makes the LU useless: report it like SUNDIALS' dense solver does, so the
  // integrator retries with a smaller step.
  const auto& lu = c->lu.matrixLU();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (lu(i, i) == 0.0) {
      c->last_flag = static_cast<int>(i + 1);
      return c->last_flag;
    }
  }
  c->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

int Solve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  const auto n = static_cast<Eigen::Index>(SUNDenseMatrix_Rows(a));
  Eigen::Map<Eigen::VectorXd> xv(N_VGetArrayPointer(x), n);
  const Eigen::Map<const Eigen::VectorXd> bv(N_VGetArrayPointer(b), n);
  Content* c = Get(s);
  c->permuted.noalias() = c->lu.permutationP() * bv;
  xv = c->permuted;
  c->lu.matrixLU().triangularView<Eigen::UnitLower>().solveInPlace(xv);
  c->lu.matrixLU().triangularView<Eigen::Upper>().solveInPlace(xv);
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

SUNLinearSolver MakeEigenDenseSolver(int size, SUNContext context) {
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
