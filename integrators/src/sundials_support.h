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

inline std::span<double> Data(N_Vector vector, int size) {
  return {N_VGetArrayPointer(vector), static_cast<std::size_t>(size)};
}

// Turns the malloc'ed string of CVodeGetReturnFlagName / ERKStepGetReturnFlagName into a
// std::string and frees it.
std::string TakeFlagName(char* malloced_name);

// Passed to SUNDIALS as user_data (and as the error handler's data).
struct CallbackBridge {
  OdeSystem* system = nullptr;
  int size = 0;
  int num_events = 0;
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
// CVLsJacFn: dense df/dx from OdeSystem::Jacobian.
int JacobianCallback(realtype t, N_Vector x, N_Vector fx, SUNMatrix jacobian, void* user_data,
                     N_Vector tmp1, N_Vector tmp2, N_Vector tmp3);
// Stores the message instead of printing it to stderr. Warnings (CV_WARNING, ARK_WARNING)
// are not failures and are dropped.
void ErrorHandler(int error_code, const char* module, const char* function, char* message,
                  void* user_data);

// "<solver> failed (<flag name>): <SUNDIALS message>; <callback message>".
std::string DescribeFailure(const char* solver, const std::string& flag_name,
                            const CallbackBridge& bridge);

// Advance for a system that observes its steps (OdeSystem::WantsSteps): the solver is driven
// one internal step at a time (CV_ONE_STEP / ARK_ONE_STEP), and after each step the part of
// it up to min(step end, t_out, located root) is handed to OdeSystem::ObserveSteps with the
// solver's interpolant. In one-step mode SUNDIALS locates roots over the whole step, also
// beyond t_out; such a root is kept pending and reported by the Advance call whose t_out
// reaches it, exactly as CV_NORMAL would report it on its next call.
//
//   loop:
//     if a root is pending at or before t_out: observe up to it, y = y(root), report it
//     if the last step reaches t_out:          observe up to t_out, y = y(t_out), return
//     observe the rest of the last step; take one more step (a root found becomes pending)
class SteppedAdvance {
 public:
  // The solver behind it (CVODE or ARKODE ERKStep).
  struct Solver {
    virtual ~Solver() = default;
    virtual double InternalTime() = 0;  // t_n, the end of the last internal step
    // One internal step towards t_out: < 0 failure, 0 success or stop time, 1 root found
    // (then *t_reached is the root and `roots` its directions, one entry per event).
    virtual int Step(double t_out, double* t_reached, std::vector<int>& roots) = 0;
    virtual int Interpolate(double t, N_Vector y) = 0;  // y(t) within the last step
  };

  // Solver over SUNDIALS functions of one shape (CVODE's and ERKStep's agree): `Evolve` is
  // CVode or ERKStepEvolve, called with `one_step` (CV_ONE_STEP, ARK_ONE_STEP), whose root
  // return is `root_return`.
  template <int (*GetTime)(void*, realtype*), int (*Evolve)(void*, realtype, N_Vector, realtype*, int),
            int (*GetRootInfo)(void*, int*), int (*GetDky)(void*, realtype, int, N_Vector),
            int one_step, int root_return>
  class Over final : public Solver {
   public:
    Over(void* memory, N_Vector state, int num_events)
        : memory_(memory), state_(state), num_events_(num_events) {}
    double InternalTime() override {
      double tn = 0.0;
      GetTime(memory_, &tn);
      return tn;
    }
    int Step(double t_out, double* t_reached, std::vector<int>& roots) override {
      const int flag = Evolve(memory_, t_out, state_, t_reached, one_step);
      if (flag < 0) return flag;
      if (flag != root_return) return 0;
      roots.resize(num_events_);
      GetRootInfo(memory_, roots.data());
      return 1;
    }
    int Interpolate(double t, N_Vector y) override { return GetDky(memory_, t, 0, y); }

   private:
    void* memory_;
    N_Vector state_;
    int num_events_;
  };

  void Reset(double t);  // at Initialize and Restart
  // `state` receives y at the returned time `t`. A flag < 0 from Solver::Step is returned as
  // `failure_flag` with status kFailure and an empty message for the caller to describe.
  AdvanceResult Advance(Solver& solver, OdeSystem& system, double t_out, long max_steps,
                        N_Vector state, N_Vector scratch, double& t, int& failure_flag);

 private:
  void Observe(Solver& solver, OdeSystem& system, double until, N_Vector scratch);

  bool pending_ = false;
  double pending_time_ = 0.0;
  std::vector<int> pending_roots_;
  double observed_until_ = 0.0;
};

}  // namespace recap::integrators::internal
