#include "cvode_integrator.h"

#include "eigen_linear_solver.h"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <stdexcept>

namespace recap::integrators {

using internal::CheckAdvanceArguments;
using internal::Failure;

void CvodeIntegrator::MemoryDeleter::operator()(void* memory) const noexcept { CVodeFree(&memory); }

CvodeIntegrator::CvodeIntegrator(const IntegratorOptions& options)
    : options_(options), context_(internal::MakeContext()) {}

CvodeIntegrator::~CvodeIntegrator() { ReleaseSolver(); }

void CvodeIntegrator::ReleaseSolver() {
  memory_.reset();
  linear_solver_.reset();
  matrix_.reset();
  state_.reset();
}

void CvodeIntegrator::Check(int flag, const char* call) const {
  if (flag >= 0) return;
  throw std::runtime_error(
      std::string(call) + " failed: " +
      internal::DescribeFailure("CVODE", internal::TakeFlagName(CVodeGetReturnFlagName(flag)),
                                bridge_));
}

std::span<const double> CvodeIntegrator::State() const {
  if (!state_) return {};
  return internal::Data(state_.get(), bridge_.size);
}

void CvodeIntegrator::Initialize(OdeSystem& system, double t0, std::span<const double> x0) {
  internal::CheckSystemAndState(system, x0);
  // x0 may be this integrator's own State(), which ReleaseSolver() frees.
  const std::vector<double> start(x0.begin(), x0.end());
  ReleaseSolver();
  bridge_ = internal::CallbackBridge{};
  bridge_.system = &system;
  bridge_.size = system.Size();
  const int n = bridge_.size;

  state_ = internal::MakeSerialVector(n, context_.get());
  std::copy(start.begin(), start.end(), N_VGetArrayPointer(state_.get()));
  t_ = t0;

  memory_.reset(CVodeCreate(CV_BDF, context_.get()));
  if (!memory_) throw std::runtime_error("CVodeCreate failed");
  void* mem = memory_.get();
  // Before anything else, so that every later message is captured instead of printed.
  Check(CVodeSetErrHandlerFn(mem, internal::ErrorHandler, &bridge_), "CVodeSetErrHandlerFn");
  Check(CVodeInit(mem, internal::RhsCallback, t0, state_.get()), "CVodeInit");
  Check(CVodeSetUserData(mem, &bridge_), "CVodeSetUserData");
  Check(CVodeSStolerances(mem, options_.rtol, options_.atol), "CVodeSStolerances");

  // CVodeCreate already attaches a Newton nonlinear solver; it needs a linear solver.
  matrix_.reset(SUNDenseMatrix(n, n, context_.get()));
  if (!matrix_) throw std::runtime_error("SUNDenseMatrix failed");
  linear_solver_.reset(internal::MakeEigenDenseSolver(n, context_.get()));
  if (!linear_solver_) throw std::runtime_error("creating the dense linear solver failed");
  Check(CVodeSetLinearSolver(mem, linear_solver_.get(), matrix_.get()), "CVodeSetLinearSolver");
  if (options_.system_jacobian && system.HasJacobian()) {
    Check(CVodeSetJacFn(mem, internal::JacobianCallback), "CVodeSetJacFn");
  }

  Check(CVodeSetMaxOrd(mem, options_.max_order), "CVodeSetMaxOrd");
  Check(CVodeSetMaxNumSteps(mem, options_.max_steps), "CVodeSetMaxNumSteps");
  if (options_.max_step > 0.0) Check(CVodeSetMaxStep(mem, options_.max_step), "CVodeSetMaxStep");
  if (options_.initial_step > 0.0) {
    Check(CVodeSetInitStep(mem, options_.initial_step), "CVodeSetInitStep");
  }
  ConfigureEvents();

  closed_segments_ = {};
  segment_ = {};
  stats_ = {};
  observe_steps_ = system.WantsSteps();
  if (observe_steps_) scratch_ = internal::MakeSerialVector(n, context_.get());
  stepped_.Reset(t0);
}

void CvodeIntegrator::ConfigureEvents() {
  void* mem = memory_.get();
  const int m = bridge_.system->NumEvents();
  bridge_.num_events = m;
  // Same count: CVODE only swaps the function pointer; a new count reallocates.
  Check(CVodeRootInit(mem, m, m > 0 ? internal::EventsCallback : nullptr), "CVodeRootInit");
  directions_.resize(m);
  roots_found_.resize(m);
  if (m == 0) return;
  for (int i = 0; i < m; ++i) directions_[i] = static_cast<int>(bridge_.system->Direction(i));
  Check(CVodeSetRootDirection(mem, directions_.data()), "CVodeSetRootDirection");
  // A g_i that is zero at a restart (we usually restart exactly at its root) is expected.
  Check(CVodeSetNoInactiveRootWarn(mem), "CVodeSetNoInactiveRootWarn");
}

void CvodeIntegrator::Restart(double t, std::span<const double> x) {
  if (!memory_) throw std::logic_error("Integrator::Restart called before Initialize");
  internal::CheckSystemAndState(*bridge_.system, x);
  if (static_cast<int>(x.size()) != bridge_.size) {
    throw std::invalid_argument("Restart: OdeSystem::Size() changed; call Initialize instead");
  }
  // CVodeReInit zeroes CVODE's counters: bank the finished segment first.
  closed_segments_ = internal::Sum(closed_segments_, segment_);
  closed_segments_.restarts += 1;
  segment_ = {};
  stats_ = closed_segments_;

  double* state = N_VGetArrayPointer(state_.get());
  if (x.data() != state) std::copy(x.begin(), x.end(), state);  // x may be State() itself
  t_ = t;
  bridge_.Clear();
  Check(CVodeReInit(memory_.get(), t, state_.get()), "CVodeReInit");
  ConfigureEvents();
  observe_steps_ = bridge_.system->WantsSteps();
  if (observe_steps_ && !scratch_) scratch_ = internal::MakeSerialVector(bridge_.size, context_.get());
  stepped_.Reset(t);
}

void CvodeIntegrator::ReadSegmentStats() {
  void* mem = memory_.get();
  long steps = 0, rhs = 0, error_fails = 0, newton_fails = 0, g_evals = 0;
  CVodeGetNumSteps(mem, &steps);
  CVodeGetNumRhsEvals(mem, &rhs);
  CVodeGetNumErrTestFails(mem, &error_fails);
  CVodeGetNumNonlinSolvConvFails(mem, &newton_fails);
  if (bridge_.num_events > 0) CVodeGetNumGEvals(mem, &g_evals);
  segment_.steps = steps;
  segment_.rhs_evaluations = rhs;
  segment_.error_test_failures = error_fails;
  segment_.newton_failures = newton_fails;
  segment_.event_evaluations = g_evals;
  // The linear solver zeroes its counters only in CVODE's initial set-up of a segment, which
  // has run once f was first called: before that they still hold the previous segment's.
  long dq_rhs = 0, jacobians = 0;
  if (rhs > 0) {
    CVodeGetNumLinRhsEvals(mem, &dq_rhs);
    CVodeGetNumJacEvals(mem, &jacobians);
  }
  segment_.rhs_evaluations += dq_rhs;
  segment_.jacobian_evaluations = jacobians;
  stats_ = internal::Sum(closed_segments_, segment_);
}

AdvanceResult CvodeIntegrator::Advance(double t_out, double t_stop) {
  if (std::string error = CheckAdvanceArguments(memory_ != nullptr, t_, t_out, t_stop);
      !error.empty()) {
    return Failure("CVODE: " + error);
  }
  if (internal::WithinRoundoff(t_, t_out)) {
    // SUNDIALS refuses such a t_out right after a (re)start (TOO_CLOSE); the state cannot
    // change by more than rounding over it anyway.
    t_ = t_out;
    return {};
  }
  void* mem = memory_.get();
  bridge_.Clear();

  // The stop time is set on every call (CVODE clears it once reached). If an earlier call with
  // a later t_stop already stepped beyond this one, CVODE only interpolates back to t_out.
  double t_internal = t_;
  CVodeGetCurrentTime(mem, &t_internal);
  if (t_stop > t_internal) {
    if (int flag = CVodeSetStopTime(mem, t_stop); flag < 0) {
      return Failure(internal::DescribeFailure(
          "CVODE", internal::TakeFlagName(CVodeGetReturnFlagName(flag)), bridge_));
    }
  }

  if (observe_steps_) return AdvanceObserved(t_out);
  double t_reached = t_;
  const int flag = CVode(mem, t_out, state_.get(), &t_reached, CV_NORMAL);
  t_ = t_reached;
  ReadSegmentStats();

  if (flag < 0) {
    return Failure(internal::DescribeFailure(
        "CVODE", internal::TakeFlagName(CVodeGetReturnFlagName(flag)), bridge_));
  }
  if (std::string error = internal::CheckFinite(State(), t_); !error.empty()) {
    return Failure("CVODE: non-finite state: " + error);
  }
  if (flag == CV_ROOT_RETURN) return RootResult();
  return {};  // CV_SUCCESS or CV_TSTOP_RETURN: t_ == t_out
}

AdvanceResult CvodeIntegrator::RootResult() {
  CVodeGetRootInfo(memory_.get(), roots_found_.data());
  AdvanceResult result;
  result.status = AdvanceStatus::kEvent;
  for (int i = 0; i < bridge_.num_events; ++i) {
    if (roots_found_[i] != 0) {
      result.events.push_back(i);
      result.signs.push_back(roots_found_[i] > 0 ? 1 : -1);
    }
  }
  return result;
}

AdvanceResult CvodeIntegrator::AdvanceObserved(double t_out) {
  internal::SteppedAdvance::Over<CVodeGetCurrentTime, CVode, CVodeGetRootInfo, CVodeGetDky,
                                 CV_ONE_STEP, CV_ROOT_RETURN>
      stepper(memory_.get(), state_.get(), bridge_.num_events);
  int flag = 0;
  AdvanceResult result = stepped_.Advance(stepper, *bridge_.system, t_out, options_.max_steps,
                                          state_.get(), scratch_.get(), t_, flag);
  ReadSegmentStats();
  if (result.status == AdvanceStatus::kFailure) {
    if (flag < 0) {
      return Failure(internal::DescribeFailure(
          "CVODE", internal::TakeFlagName(CVodeGetReturnFlagName(flag)), bridge_));
    }
    result.message = "CVODE: " + result.message;
    return result;
  }
  if (std::string error = internal::CheckFinite(State(), t_); !error.empty()) {
    return Failure("CVODE: non-finite state: " + error);
  }
  return result;
}

}  // namespace recap::integrators
