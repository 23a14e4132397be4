// Private glue between recap's OdeSystem and SUNDIALS 6.4 (CVODE and ARKODE share it):
// RAII owners for every SUNDIALS object, the C callbacks ("trampolines") and the capture of
// SUNDIALS' error messages.
//
// Callbacks never let an exception escape into C: they catch, store the message in the
// CallbackBridge and return -1 (unrecoverable), so the solver stops and the integrator turns
// the stored text into AdvanceStatus::kFailure. The success path allocates nothing: N_Vector
// data are wrapped in std::span and the failure text is composed only when something failed.
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include <algorithm>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "common.h"
#include "recap/integrators/ode.h"

namespace recap::integrators::internal {

static_assert(std::is_same_v<realtype, double>, "recap needs SUNDIALS built with double");

struct ContextDeleter {
  void operator()(SUNContext context) const noexcept { SUNContext_Free(&context); }
};
struct VectorDeleter {
  void operator()(N_Vector vector) const noexcept { N_VDestroy(vector); }
};
struct MatrixDeleter {
  void operator()(SUNMatrix matrix) const noexcept { SUNMatDestroy(matrix); }
};
struct LinearSolverDeleter {
  void operator()(SUNLinearSolver solver) const noexcept { SUNLinSolFree(solver); }
};

using ContextPtr = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDeleter>;
using VectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;
using MatrixPtr = std::unique_ptr<std::remove_pointer_t<SUNMatrix>, MatrixDeleter>;
using LinearSolverPtr =
    std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, LinearSolverDeleter>;

// Throw std::runtime_error on failure (set-up time only, never inside a callback).
ContextPtr MakeContext();
VectorPtr MakeSerialVector(int size, SUNContext context);
// A serial vector over `data` (which must outlive it and is not freed with it).
VectorPtr MakeSerialVector(std::span<double> data, SUNContext context);

inline std::span<double> Data(N_Vector vector, int size) {
  return {N_VGetArrayPointer(vector), static_cast<std::size_t>(size)};
}

// Turns the malloc'ed string of CVodeGetReturnFlagName / ERKStepGetReturnFlagName into a
// std::string and frees it.
std::string TakeFlagName(char* malloced_name);

// Passed to SUNDIALS as user_data (and as the error handler's data).
struct CallbackBridge {
  OdeSystem* system = nullptr;
  int size = 0;  // OdeSystem::Size()
  int num_events = 0;
  // The solver integrates the first solver_size = size - quadratures components (CVODE with
  // OdeSystem::NumQuadratures() > 0; else all of them). The callbacks then hand the system
  // the full state in x: the solver's part copied in, the quadratures as they were at the
  // last (re)start (the system must not read them).
  int solver_size = 0;
  int quadratures = 0;
  std::vector<double> x, xdot;  // size components, only with quadratures

  void SetQuadratures(int q) {
    quadratures = q;
    solver_size = size - q;
    x.assign(q > 0 ? size : 0, 0.0);
    xdot.assign(q > 0 ? size : 0, 0.0);
  }
  void SetStaleQuadratures(std::span<const double> state) {
    if (quadratures > 0) std::copy(state.end() - quadratures, state.end(), x.end() - quadratures);
  }
  CallbackErrors errors;
  // Last message of SUNDIALS' error handler (warnings excluded) since the last Clear().
  std::string solver_message;

  void Clear() {
    errors.Clear();
    solver_message.clear();
  }
};

// Signatures shared by CVRhsFn/ARKRhsFn, CVRootFn/ARKRootFn, CVErrHandlerFn/ARKErrHandlerFn.
int RhsCallback(realtype t, N_Vector x, N_Vector xdot, void* user_data);
int EventsCallback(realtype t, N_Vector x, realtype* g, void* user_data);
// CVQuadRhsFn (CVODES): the quadratures' derivative from OdeSystem::QuadratureRhs.
int QuadratureRhsCallback(realtype t, N_Vector x, N_Vector qdot, void* user_data);
// CVLsJacFn: dense df/dx from OdeSystem::Jacobian (solver_size x solver_size).
int JacobianCallback(realtype t, N_Vector x, N_Vector fx, SUNMatrix jacobian, void* user_data,
                     N_Vector tmp1, N_Vector tmp2, N_Vector tmp3);
// Stores the message instead of printing it to stderr. Warnings (CV_WARNING, ARK_WARNING)
// are not failures and are dropped.
void ErrorHandler(int error_code, const char* module, const char* function, char* message,
                  void* user_data);

// "<solver> failed (<flag name>): <SUNDIALS message>; <callback message>".
std::string DescribeFailure(const char* solver, const std::string& flag_name,
                            const CallbackBridge& bridge);

}  // namespace recap::integrators::internal
