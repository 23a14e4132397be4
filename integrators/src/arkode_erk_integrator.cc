#include "arkode_erk_integrator.h"

#include <arkode/arkode_erkstep.h>

#include <algorithm>
#include <stdexcept>

namespace recap::integrators {

using internal::CheckAdvanceArguments;
using internal::Failure;

namespace {

std::string FlagName(int flag) { return internal::TakeFlagName(ERKStepGetReturnFlagName(flag)); }

}  // namespace

void ArkodeErkIntegrator::MemoryDeleter::operator()(void* memory) const noexcept {
  ERKStepFree(&memory);
}

ArkodeErkIntegrator::ArkodeErkIntegrator(const IntegratorOptions& options)
    : options_(options), context_(internal::MakeContext()) {}

ArkodeErkIntegrator::~ArkodeErkIntegrator() { ReleaseSolver(); }

void ArkodeErkIntegrator::ReleaseSolver() {
  memory_.reset();
  start_state_.reset();
  state_.reset();
}

void ArkodeErkIntegrator::Check(int flag, const char* call) const {
  if (flag >= 0) return;
  throw std::runtime_error(std::string(call) + " failed: " +
                           internal::DescribeFailure("ARKODE ERKStep", FlagName(flag), bridge_));
}

std::span<const double> ArkodeErkIntegrator::State() const {
  if (!state_) return {};
  return internal::Data(state_.get(), bridge_.size);
}

void ArkodeErkIntegrator::Initialize(OdeSystem& system, double t0, std::span<const double> x0) {
  internal::CheckSystemAndState(system, x0);
  // x0 may be this integrator's own State(), which ReleaseSolver() frees.
  const std::vector<double> start(x0.begin(), x0.end());
  ReleaseSolver();
  bridge_ = internal::CallbackBridge{};
  bridge_.system = &system;
  bridge_.size = system.Size();

  state_ = internal::MakeSerialVector(bridge_.size, context_.get());
  start_state_ = internal::MakeSerialVector(bridge_.size, context_.get());
  std::copy(start.begin(), start.end(), N_VGetArrayPointer(state_.get()));
  t_ = t0;

  memory_.reset(ERKStepCreate(internal::RhsCallback, t0, state_.get(), context_.get()));
  if (!memory_) throw std::runtime_error("ERKStepCreate failed");
  void* mem = memory_.get();
  Check(ERKStepSetErrHandlerFn(mem, internal::ErrorHandler, &bridge_), "ERKStepSetErrHandlerFn");
  Check(ERKStepSetUserData(mem, &bridge_), "ERKStepSetUserData");
  Check(ERKStepSStolerances(mem, options_.rtol, options_.atol), "ERKStepSStolerances");
  Check(ERKStepSetMaxNumSteps(mem, options_.max_steps), "ERKStepSetMaxNumSteps");
  if (options_.max_step > 0.0) {
    Check(ERKStepSetMaxStep(mem, options_.max_step), "ERKStepSetMaxStep");
  }
  if (options_.initial_step > 0.0) {
    Check(ERKStepSetInitStep(mem, options_.initial_step), "ERKStepSetInitStep");
  }
  ConfigureEvents();

  closed_segments_ = {};
  segment_ = {};
  stats_ = {};
  observe_steps_ = system.WantsSteps();
  if (observe_steps_) scratch_ = internal::MakeSerialVector(bridge_.size, context_.get());
  stepped_.Reset(t0);
}

void ArkodeErkIntegrator::ConfigureEvents() {
  void* mem = memory_.get();
  const int m = bridge_.system->NumEvents();
  bridge_.num_events = m;
  Check(ERKStepRootInit(mem, m, m > 0 ? internal::EventsCallback : nullptr), "ERKStepRootInit");
  directions_.resize(m);
  roots_found_.resize(m);
  if (m == 0) return;
  for (int i = 0; i < m; ++i) directions_[i] = static_cast<int>(bridge_.system->Direction(i));
  Check(ERKStepSetRootDirection(mem, directions_.data()), "ERKStepSetRootDirection");
  // A g_i that is zero at a restart (we usually restart exactly at its root) is expected.
  Check(ERKStepSetNoInactiveRootWarn(mem), "ERKStepSetNoInactiveRootWarn");
}

void ArkodeErkIntegrator::Restart(double t, std::span<const double> x) {
  if (!memory_) throw std::logic_error("Integrator::Restart called before Initialize");
  internal::CheckSystemAndState(*bridge_.system, x);
  if (static_cast<int>(x.size()) != bridge_.size) {
    throw std::invalid_argument("Restart: OdeSystem::Size() changed; call Initialize instead");
  }
  // ERKStepReInit zeroes ARKODE's counters: bank the finished segment first.
  closed_segments_ = internal::Sum(closed_segments_, segment_);
  closed_segments_.restarts += 1;
  segment_ = {};
  stats_ = closed_segments_;

  double* state = N_VGetArrayPointer(state_.get());
  if (x.data() != state) std::copy(x.begin(), x.end(), state);  // x may be State() itself
  t_ = t;
  bridge_.Clear();
  Check(ERKStepReInit(memory_.get(), internal::RhsCallback, t, state_.get()), "ERKStepReInit");
  ConfigureEvents();
  observe_steps_ = bridge_.system->WantsSteps();
  if (observe_steps_ && !scratch_) scratch_ = internal::MakeSerialVector(bridge_.size, context_.get());
  stepped_.Reset(t);
}

void ArkodeErkIntegrator::ReadSegmentStats() {
  void* mem = memory_.get();
  long steps = 0, rhs = 0, error_fails = 0, g_evals = 0;
  ERKStepGetNumSteps(mem, &steps);
  ERKStepGetNumRhsEvals(mem, &rhs);
  ERKStepGetNumErrTestFails(mem, &error_fails);
  // Without event functions ARKODE 6.4 leaves its g-evaluation counter uninitialized.
  if (bridge_.num_events > 0) ERKStepGetNumGEvals(mem, &g_evals);
  segment_.steps = steps;
  segment_.rhs_evaluations = rhs;
  segment_.error_test_failures = error_fails;
  segment_.event_evaluations = g_evals;
  stats_ = internal::Sum(closed_segments_, segment_);
}

AdvanceResult ArkodeErkIntegrator::Advance(double t_out, double t_stop) {
  if (std::string error = CheckAdvanceArguments(memory_ != nullptr, t_, t_out, t_stop);
      !error.empty()) {
    return Failure("ARKODE ERKStep: " + error);
  }
  if (internal::WithinRoundoff(t_, t_out)) {
    // SUNDIALS refuses such a t_out right after a (re)start (TOO_CLOSE); the state cannot
    // change by more than rounding over it anyway.
    t_ = t_out;
    return {};
  }
  void* mem = memory_.get();
  bridge_.Clear();

  // As for CVODE: set the stop time on every call unless the solver is already beyond it.
  double t_internal = t_;
  ERKStepGetCurrentTime(mem, &t_internal);
  if (t_stop > t_internal) {
    if (int flag = ERKStepSetStopTime(mem, t_stop); flag < 0) {
      return Failure(internal::DescribeFailure("ARKODE ERKStep", FlagName(flag), bridge_));
    }
  }

  // On failure ARKODE 6.4 returns the time of the failed stage with the state of the last
  // step, a mismatched pair: keep the starting point to report a consistent one instead.
  const double t_start = t_;
  N_VScale(1.0, state_.get(), start_state_.get());
  if (observe_steps_) {
    internal::SteppedAdvance::Over<ERKStepGetCurrentTime, ERKStepEvolve, ERKStepGetRootInfo,
                                   ERKStepGetDky, ARK_ONE_STEP, ARK_ROOT_RETURN>
        stepper(mem, state_.get(), bridge_.num_events);
    int failure_flag = 0;
    AdvanceResult result = stepped_.Advance(stepper, *bridge_.system, t_out, options_.max_steps,
                                            state_.get(), scratch_.get(), t_, failure_flag);
    ReadSegmentStats();
    if (result.status == AdvanceStatus::kFailure) {
      t_ = t_start;
      N_VScale(1.0, start_state_.get(), state_.get());
      if (failure_flag < 0) {
        return Failure(internal::DescribeFailure("ARKODE ERKStep", FlagName(failure_flag), bridge_));
      }
      result.message = "ARKODE ERKStep: " + result.message;
      return result;
    }
    if (std::string error = internal::CheckFinite(State(), t_); !error.empty()) {
      return Failure("ARKODE ERKStep: non-finite state: " + error);
    }
    return result;
  }
  double t_reached = t_;
  const int flag = ERKStepEvolve(mem, t_out, state_.get(), &t_reached, ARK_NORMAL);
  t_ = t_reached;
  ReadSegmentStats();

  if (flag < 0) {
    t_ = t_start;
    N_VScale(1.0, start_state_.get(), state_.get());
    return Failure(internal::DescribeFailure("ARKODE ERKStep", FlagName(flag), bridge_));
  }
  if (std::string error = internal::CheckFinite(State(), t_); !error.empty()) {
    return Failure("ARKODE ERKStep: non-finite state: " + error);
  }
  AdvanceResult result;
  if (flag == ARK_ROOT_RETURN) {
    ERKStepGetRootInfo(mem, roots_found_.data());
    result.status = AdvanceStatus::kEvent;
    for (int i = 0; i < bridge_.num_events; ++i) {
      if (roots_found_[i] != 0) {
        result.events.push_back(i);
        result.signs.push_back(roots_found_[i] > 0 ? 1 : -1);
      }
    }
  }
  return result;  // ARK_SUCCESS or ARK_TSTOP_RETURN: t_ == t_out
}

}  // namespace recap::integrators
