#include "cvode_integrator.h"

#include "compiled_sundials_ops.h"
#include "small_dense_solver.h"

#include <cvodes/cvodes.h>
#include <cvodes/cvodes_ls.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <stdexcept>
#include <vector>

namespace recap::integrators {
namespace {

void FreeCvode(void** memory) { CVodeFree(memory); }

constexpr internal::SolverApi kCvodeApi{
    "CVODE", "CVode", CVodeGetReturnFlagName, FreeCvode, CVodeSetErrHandlerFn, CVodeSetUserData,
    CVodeSStolerances, CVodeSetMaxNumSteps, CVodeSetMaxStep, CVodeSetInitStep, CVodeRootInit,
    CVodeSetRootDirection, CVodeSetNoInactiveRootWarn, CVodeGetRootInfo, CVodeGetCurrentTime,
    CVodeSetStopTime, CVode, CVodeGetDky, CVodeGetNumSteps, CVodeGetNumRhsEvals,
    CVodeGetNumErrTestFails, CVodeGetNumGEvals, CV_NORMAL, CV_ONE_STEP, CV_ROOT_RETURN};

}  // namespace

CvodeIntegrator::CvodeIntegrator(const IntegratorOptions& options)
    : SundialsIntegrator(kCvodeApi, options, /*restore_on_failure=*/false) {}

void CvodeIntegrator::ReleaseSolverObjects() {
  linear_solver_.reset();
  matrix_.reset();
}

void* CvodeIntegrator::Create(double /*t0*/) {
  void* memory = CVodeCreate(CV_BDF, Context());
  if (memory == nullptr) throw std::runtime_error("CVodeCreate failed");
  return memory;
}

void CvodeIntegrator::Init(double t0) {
  Check(CVodeInit(Memory(), internal::RhsCallback, t0, SolverState()), "Init");
}

void CvodeIntegrator::Configure(OdeSystem& system) {
  void* mem = Memory();
  const int n = Bridge().solver_size;
  // CVodeCreate already attaches a Newton nonlinear solver; it needs a linear solver.
  matrix_.reset(SUNDenseMatrix(n, n, Context()));
  if (!matrix_) throw std::runtime_error("SUNDenseMatrix failed");
  internal::InstallCompiledDenseMatrixOps(matrix_.get());
  // The kinematic pairs' rows are eliminated only where the matrix is I - gamma J of f
  // itself (the pairs describe f, so any Jacobian of it, exact or a difference quotient).
  const std::vector<OdeSystem::KinematicPair> pairs = system.KinematicPairs();
  std::vector<bool> eliminated(static_cast<std::size_t>(n), false);
  for (const auto& [i, j] : pairs) {
    if (i < 0 || i >= n || j < 0 || j >= n || i == j || eliminated[static_cast<std::size_t>(i)])
      throw std::invalid_argument("KinematicPairs: a pair outside the Newton system or repeated");
    eliminated[static_cast<std::size_t>(i)] = true;
  }
  for (const auto& [i, j] : pairs) {
    if (eliminated[static_cast<std::size_t>(j)])
      throw std::invalid_argument("KinematicPairs: a velocity that is itself a position of a pair");
  }
  linear_solver_.reset(internal::MakeSmallDenseSolver(n, Context(), pairs));
  if (!linear_solver_) throw std::runtime_error("creating the dense linear solver failed");
  Check(CVodeSetLinearSolver(mem, linear_solver_.get(), matrix_.get()), "SetLinearSolver");
  if (Options().system_jacobian && system.HasJacobian()) {
    Check(CVodeSetJacFn(mem, internal::JacobianCallback), "SetJacFn");
    if (Options().max_steps_between_jacobians > 0) {
      Check(CVodeSetJacEvalFrequency(mem, Options().max_steps_between_jacobians),
            "SetJacEvalFrequency");
    }
  }
  Check(CVodeSetMaxOrd(mem, Options().max_order), "SetMaxOrd");
  if (Quadratures() != nullptr) {
    Check(CVodeQuadInit(mem, internal::QuadratureRhsCallback, Quadratures()), "QuadInit");
    Check(CVodeQuadSStolerances(mem, Options().rtol, Options().atol), "QuadSStolerances");
    Check(CVodeSetQuadErrCon(mem, Options().quadrature_error_control ? SUNTRUE : SUNFALSE),
          "SetQuadErrCon");
  }
}

void CvodeIntegrator::ReInit(double t) {
  Check(CVodeReInit(Memory(), t, SolverState()), "ReInit");
  if (Quadratures() != nullptr) Check(CVodeQuadReInit(Memory(), Quadratures()), "QuadReInit");
}

int CvodeIntegrator::GetQuadratures(double t, N_Vector q) {
  return CVodeGetQuadDky(Memory(), t, 0, q);
}

void CvodeIntegrator::ReadSolverStats(IntegratorStats& segment) {
  void* mem = Memory();
  long newton_fails = 0;
  CVodeGetNumNonlinSolvConvFails(mem, &newton_fails);
  segment.newton_failures = newton_fails;
  if (Quadratures() != nullptr) {
    long quadrature_rhs = 0, quadrature_error_fails = 0;
    CVodeGetQuadNumRhsEvals(mem, &quadrature_rhs);
    CVodeGetQuadNumErrTestFails(mem, &quadrature_error_fails);
    segment.quadrature_evaluations = quadrature_rhs;
    segment.error_test_failures += quadrature_error_fails;
  }
  // The linear solver zeroes its counters only in CVODE's initial set-up of a segment, which
  // has run once f was first called: before that they still hold the previous segment's.
  long dq_rhs = 0, jacobians = 0;
  if (segment.rhs_evaluations > 0) {
    CVodeGetNumLinRhsEvals(mem, &dq_rhs);
    CVodeGetNumJacEvals(mem, &jacobians);
  }
  segment.rhs_evaluations += dq_rhs;
  segment.jacobian_evaluations = jacobians;
}

}  // namespace recap::integrators
