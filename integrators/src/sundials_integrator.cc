#include "sundials_integrator.h"

#include <algorithm>
#include <stdexcept>

namespace recap::integrators::internal {

// The solver's interpolant on the observed part of its last step.
class SundialsIntegrator::DenseOutputOfStep final : public DenseOutput {
 public:
  explicit DenseOutputOfStep(SundialsIntegrator& integrator) : integrator_(integrator) {}
  void Evaluate(double t, std::span<double> x) const override {
    EvaluateWithoutQuadratures(t, x);
    StateBuffer& scratch = integrator_.scratch_;
    if (!scratch.quadratures) return;
    integrator_.GetQuadratures(t, scratch.quadratures.get());
    const int solved = integrator_.bridge_.solver_size;
    std::copy(scratch.x.begin() + solved, scratch.x.end(), x.data() + solved);
  }
  void EvaluateWithoutQuadratures(double t, std::span<double> x) const override {
    const int solved = integrator_.bridge_.solver_size;
    // At the end of the step the solver has just returned, its solution is in buffer_: the
    // interpolant there gives the same numbers (y_n), for more work.
    if (t == integrator_.solver_holds_step_end_) {
      const std::vector<double>& at_end = integrator_.buffer_.x;
      std::copy(at_end.begin(), at_end.begin() + solved, x.data());
      return;
    }
    StateBuffer& scratch = integrator_.scratch_;
    integrator_.api_.get_dky(integrator_.memory_, t, 0, scratch.solver.get());
    std::copy(scratch.x.begin(), scratch.x.begin() + solved, x.data());
  }

 private:
  SundialsIntegrator& integrator_;
};

SundialsIntegrator::SundialsIntegrator(const SolverApi& api, const IntegratorOptions& options,
                                       bool restore_on_failure)
    : api_(api),
      options_(options),
      restore_on_failure_(restore_on_failure),
      context_(MakeContext()) {}

SundialsIntegrator::~SundialsIntegrator() {
  // A back-end's destructor has already called Release(); this frees what is left.
  if (memory_ != nullptr) api_.free(&memory_);
}

void SundialsIntegrator::Release() {
  if (memory_ != nullptr) api_.free(&memory_);
  memory_ = nullptr;
  ReleaseSolverObjects();
  for (StateBuffer* b : {&buffer_, &scratch_}) {
    b->solver.reset();
    b->quadratures.reset();
  }
}

void SundialsIntegrator::Check(int flag, const char* call) const {
  if (flag >= 0) return;
  throw std::runtime_error(std::string(api_.prefix) + call + " failed: " + SolverFailure(flag));
}

std::string SundialsIntegrator::SolverFailure(int flag) const {
  return DescribeFailure(api_.name, TakeFlagName(api_.return_flag_name(flag)), bridge_);
}

std::span<const double> SundialsIntegrator::State() const {
  if (!buffer_.solver) return {};
  return {buffer_.x.data(), buffer_.x.size()};
}

void SundialsIntegrator::MakeBuffer(StateBuffer& buffer, int size, int quadratures) {
  buffer.x.assign(static_cast<std::size_t>(size), 0.0);
  buffer.solver = MakeSerialVector(std::span<double>(buffer.x.data(), size - quadratures),
                                   context_.get());
  if (quadratures > 0) {
    buffer.quadratures = MakeSerialVector(
        std::span<double>(buffer.x.data() + size - quadratures, quadratures), context_.get());
  }
}

void SundialsIntegrator::Initialize(OdeSystem& system, double t0, std::span<const double> x0) {
  CheckSystemAndState(system, x0);
  // x0 may be this integrator's own State(), which Release() frees.
  const std::vector<double> start(x0.begin(), x0.end());
  Release();
  bridge_ = CallbackBridge{};
  bridge_.system = &system;
  bridge_.size = system.Size();
  const int n = bridge_.size;
  const int q = SolverQuadratures(system);
  bridge_.SetQuadratures(q);

  MakeBuffer(buffer_, n, q);
  MakeBuffer(scratch_, n, q);
  std::copy(start.begin(), start.end(), buffer_.x.begin());
  if (restore_on_failure_) start_.assign(start.begin(), start.end());
  bridge_.SetStaleQuadratures(buffer_.x);
  t_ = t0;

  memory_ = Create(t0);
  void* mem = memory_;
  // Before anything else, so that every later message is captured instead of printed.
  Check(api_.set_err_handler(mem, ErrorHandler, &bridge_), "SetErrHandlerFn");
  Init(t0);
  Check(api_.set_user_data(mem, &bridge_), "SetUserData");
  Check(api_.ss_tolerances(mem, options_.rtol, options_.atol), "SStolerances");
  Configure(system);
  Check(api_.set_max_num_steps(mem, options_.max_steps), "SetMaxNumSteps");
  if (options_.max_step > 0.0) Check(api_.set_max_step(mem, options_.max_step), "SetMaxStep");
  if (options_.initial_step > 0.0) {
    Check(api_.set_init_step(mem, options_.initial_step), "SetInitStep");
  }
  ConfigureEvents();

  closed_segments_ = {};
  segment_ = {};
  stats_ = {};
  observe_steps_ = system.WantsSteps();
  ResetStepping(t0);
}

void SundialsIntegrator::ConfigureEvents() {
  void* mem = memory_;
  const int m = bridge_.system->NumEvents();
  bridge_.num_events = m;
  // Same count: SUNDIALS only swaps the function pointer; a new count reallocates.
  Check(api_.root_init(mem, m, m > 0 ? EventsCallback : nullptr), "RootInit");
  directions_.resize(m);
  roots_found_.resize(m);
  if (m == 0) return;
  for (int i = 0; i < m; ++i) directions_[i] = static_cast<int>(bridge_.system->Direction(i));
  Check(api_.set_root_direction(mem, directions_.data()), "SetRootDirection");
  // A g_i that is zero at a restart (we usually restart exactly at its root) is expected.
  Check(api_.set_no_inactive_root_warn(mem), "SetNoInactiveRootWarn");
}

void SundialsIntegrator::Restart(double t, std::span<const double> x) {
  if (memory_ == nullptr) throw std::logic_error("Integrator::Restart called before Initialize");
  CheckSystemAndState(*bridge_.system, x);
  if (static_cast<int>(x.size()) != bridge_.size) {
    throw std::invalid_argument("Restart: OdeSystem::Size() changed; call Initialize instead");
  }
  // ReInit zeroes the solver's counters: bank the finished segment first.
  closed_segments_ = Sum(closed_segments_, segment_);
  closed_segments_.restarts += 1;
  segment_ = {};
  stats_ = closed_segments_;

  double* state = buffer_.x.data();
  if (x.data() != state) std::copy(x.begin(), x.end(), state);  // x may be State() itself
  bridge_.SetStaleQuadratures(buffer_.x);
  t_ = t;
  bridge_.Clear();
  ReInit(t);
  ConfigureEvents();
  observe_steps_ = bridge_.system->WantsSteps();
  ResetStepping(t);
}

void SundialsIntegrator::ReadSegmentStats() {
  void* mem = memory_;
  long steps = 0, rhs = 0, error_fails = 0, g_evals = 0;
  api_.get_num_steps(mem, &steps);
  api_.get_num_rhs_evals(mem, &rhs);
  api_.get_num_err_test_fails(mem, &error_fails);
  // Without event functions ARKODE 6.4 leaves its g-evaluation counter uninitialized.
  if (bridge_.num_events > 0) api_.get_num_g_evals(mem, &g_evals);
  segment_.steps = steps;
  segment_.rhs_evaluations = rhs;
  segment_.error_test_failures = error_fails;
  segment_.event_evaluations = g_evals;
  ReadSolverStats(segment_);
  stats_ = Sum(closed_segments_, segment_);
}

void SundialsIntegrator::Interpolate(double t, StateBuffer& buffer) {
  if (&buffer == &buffer_) solver_holds_step_end_ = kNoStepEnd;
  api_.get_dky(memory_, t, 0, buffer.solver.get());
  if (buffer.quadratures) GetQuadratures(t, buffer.quadratures.get());
}

AdvanceResult SundialsIntegrator::Advance(double t_out, double t_stop) {
  if (std::string error = CheckAdvanceArguments(memory_ != nullptr, t_, t_out, t_stop);
      !error.empty()) {
    return Failure(std::string(api_.name) + ": " + error);
  }
  if (WithinRoundoff(t_, t_out)) {
    // SUNDIALS refuses such a t_out right after a (re)start (TOO_CLOSE); the state cannot
    // change by more than rounding over it anyway.
    t_ = t_out;
    return {};
  }
  void* mem = memory_;
  bridge_.Clear();

  // The stop time is set on every call (SUNDIALS clears it once reached). If an earlier call
  // with a later t_stop already stepped beyond this one, the solver only interpolates back to
  // t_out.
  double t_internal = t_;
  api_.get_current_time(mem, &t_internal);
  if (t_stop > t_internal) {
    if (int flag = api_.set_stop_time(mem, t_stop); flag < 0) return Failure(SolverFailure(flag));
  }

  const double t_start = t_;
  if (restore_on_failure_) std::copy(buffer_.x.begin(), buffer_.x.end(), start_.begin());
  int failure_flag = 0;
  AdvanceResult result =
      observe_steps_ ? AdvanceObserved(t_out, failure_flag) : AdvanceNormal(t_out, failure_flag);
  ReadSegmentStats();
  if (result.status == AdvanceStatus::kFailure) {
    if (restore_on_failure_) {
      t_ = t_start;
      std::copy(start_.begin(), start_.end(), buffer_.x.begin());
    }
    if (failure_flag < 0) return Failure(SolverFailure(failure_flag));
    result.message = std::string(api_.name) + ": " + result.message;
    return result;
  }
  if (std::string error = CheckFinite(State(), t_); !error.empty()) {
    return Failure(std::string(api_.name) + ": non-finite state: " + error);
  }
  return result;
}

AdvanceResult SundialsIntegrator::AdvanceNormal(double t_out, int& failure_flag) {
  double t_reached = t_;
  solver_holds_step_end_ = kNoStepEnd;
  const int flag = api_.evolve(memory_, t_out, buffer_.solver.get(), &t_reached, api_.normal);
  t_ = t_reached;
  if (buffer_.quadratures) GetQuadratures(t_, buffer_.quadratures.get());
  if (flag < 0) {
    failure_flag = flag;
    return Failure("");
  }
  if (flag == api_.root_return) {
    api_.get_root_info(memory_, roots_found_.data());
    return RootResult(roots_found_);
  }
  return {};  // success or the stop time: t_ == t_out
}

AdvanceResult SundialsIntegrator::RootResult(const std::vector<int>& roots) const {
  AdvanceResult result;
  result.status = AdvanceStatus::kEvent;
  for (int i = 0; i < static_cast<int>(roots.size()); ++i) {
    if (roots[i] != 0) {
      result.events.push_back(i);
      result.signs.push_back(roots[i] > 0 ? 1 : -1);
    }
  }
  return result;
}

void SundialsIntegrator::ResetStepping(double t) {
  solver_holds_step_end_ = kNoStepEnd;
  pending_ = false;
  step_searched_only_to_last_return_ = false;
  observed_until_ = t;
}

void SundialsIntegrator::Observe(double until) {
  if (!(until > observed_until_)) return;
  const DenseOutputOfStep dense(*this);
  bridge_.system->ObserveSteps(observed_until_, until, dense);
  observed_until_ = until;
}

AdvanceResult SundialsIntegrator::AdvanceObserved(double t_out, int& failure_flag) {
  for (long steps = 0;;) {
    if (pending_ && pending_time_ <= t_out) {
      pending_ = false;
      step_searched_only_to_last_return_ = true;
      Observe(pending_time_);
      Interpolate(pending_time_, buffer_);
      t_ = pending_time_;
      return RootResult(roots_found_);
    }
    double tn = 0.0;
    api_.get_current_time(memory_, &tn);  // t_n, the end of the last internal step
    if (tn >= t_out && step_searched_only_to_last_return_) {
      // Another root may lie between the reported one and t_out: in normal mode the solver
      // searches up to t_out by interpolation (no step), and returns there or at that root.
      double t_reached = t_out;
      const int flag = api_.evolve(memory_, t_out, buffer_.solver.get(), &t_reached, api_.normal);
      solver_holds_step_end_ = kNoStepEnd;
      if (flag < 0) {
        failure_flag = flag;
        return Failure("");
      }
      if (flag == api_.root_return) {
        api_.get_root_info(memory_, roots_found_.data());
        pending_ = true;
        pending_time_ = t_reached;  // <= t_out: reported at the top of the loop
        continue;
      }
      // No root up to t_out; the solver has searched the step up to t_out now, and the flag
      // stays: (t_out, t_n] is still unsearched.
    }
    if (tn >= t_out) {
      Observe(t_out);
      Interpolate(t_out, buffer_);
      t_ = t_out;
      return {};
    }
    Observe(tn);  // no root pending here: it would lie beyond tn
    if (++steps > options_.max_steps) {
      return Failure("too much work: max_steps = " + std::to_string(options_.max_steps) +
                     " steps taken in one Advance call before reaching t_out = " +
                     std::to_string(t_out));
    }
    double t_reached = tn;
    const int flag =
        api_.evolve(memory_, t_out, buffer_.solver.get(), &t_reached, api_.one_step);
    // A plain step's return leaves y(t_n) in buffer_ (a root's or the stop time's may not).
    solver_holds_step_end_ = flag == 0 ? t_reached : kNoStepEnd;
    if (flag < 0) {
      failure_flag = flag;
      return Failure("");
    }
    // Whatever it returned, the solver searched everything up to t_reached.
    step_searched_only_to_last_return_ = false;
    if (flag == api_.root_return) {
      api_.get_root_info(memory_, roots_found_.data());
      pending_ = true;
      pending_time_ = t_reached;
    }
  }
}

}  // namespace recap::integrators::internal
