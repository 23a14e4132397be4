// The one shape of recap's SUNDIALS back-ends (CVODE BDF and ARKODE ERKStep): this base owns
// what they share, each back-end supplies only its SUNDIALS calls.
//
//   shared here                              per back-end (the virtual hooks below)
//   -----------------------------------      ------------------------------------------------
//   the state vector (State())               Create / Init: the solver memory, CVodeInit
//   options common to both (tolerances,      Configure: linear solver, Jacobian, max order,
//     max steps, step limits), events and      quadratures (CVODE)
//     their directions, the stop time        ReInit at a restart
//   statistics: closed segments + current    ReadSolverStats: counters only one solver has
//   Advance: normal or one step at a time    the quadrature part of the state (CVODE)
//     with the step observer, root results
//
// The functions of the same signature in both solvers (CVodeSetStopTime and
// ERKStepSetStopTime, CVode and ERKStepEvolve, ...) come in a SolverApi table.
//
// Stepping with an observer (OdeSystem::WantsSteps): the solver is driven one internal step
// at a time (CV_ONE_STEP / ARK_ONE_STEP), and after each step the part of it up to
// min(step end, t_out, located root) is handed to OdeSystem::ObserveSteps with the solver's
// interpolant. In one-step mode SUNDIALS locates roots over the whole step, also beyond
// t_out; such a root is kept pending and reported by the Advance call whose t_out reaches
// it, exactly as the normal mode would report it on its next call. SUNDIALS looks for the
// next root after a reported one only on its next call, so once a root of the last step has
// been reported, the rest of that step is searched by a normal-mode call up to t_out (which
// interpolates and takes no step) before t_out is returned.
//
//   loop:
//     if a root is pending at or before t_out: observe up to it, y = y(root), report it
//     if the last step reaches t_out:
//       if a root of this step was reported: search (that root, t_out]; one found is pending
//       else:                                observe up to t_out, y = y(t_out), return
//     observe the rest of the last step; take one more step (a root found becomes pending)
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "recap/integrators/integrator.h"
#include "sundials_support.h"

namespace recap::integrators::internal {

// The functions CVODE and ERKStep share by signature, and their mode and return constants.
struct SolverApi {
  const char* name;    // in failure messages: "CVODE", "ARKODE ERKStep"
  const char* prefix;  // of the function names, in set-up errors: "CVode", "ERKStep"
  char* (*return_flag_name)(long);
  void (*free)(void**);
  int (*set_err_handler)(void*, void (*)(int, const char*, const char*, char*, void*), void*);
  int (*set_user_data)(void*, void*);
  int (*ss_tolerances)(void*, realtype, realtype);
  int (*set_max_num_steps)(void*, long);
  int (*set_max_step)(void*, realtype);
  int (*set_init_step)(void*, realtype);
  int (*root_init)(void*, int, int (*)(realtype, N_Vector, realtype*, void*));
  int (*set_root_direction)(void*, int*);
  int (*set_no_inactive_root_warn)(void*);
  int (*get_root_info)(void*, int*);
  int (*get_current_time)(void*, realtype*);
  int (*set_stop_time)(void*, realtype);
  int (*evolve)(void*, realtype, N_Vector, realtype*, int);
  int (*get_dky)(void*, realtype, int, N_Vector);
  int (*get_num_steps)(void*, long*);
  int (*get_num_rhs_evals)(void*, long*);
  int (*get_num_err_test_fails)(void*, long*);
  int (*get_num_g_evals)(void*, long*);
  int normal;       // CV_NORMAL, ARK_NORMAL
  int one_step;     // CV_ONE_STEP, ARK_ONE_STEP
  int root_return;  // CV_ROOT_RETURN, ARK_ROOT_RETURN
};

class SundialsIntegrator : public Integrator {
 public:
  ~SundialsIntegrator() override;
  SundialsIntegrator(const SundialsIntegrator&) = delete;
  SundialsIntegrator& operator=(const SundialsIntegrator&) = delete;

  void Initialize(OdeSystem& system, double t0, std::span<const double> x0) override;
  void Restart(double t, std::span<const double> x) override;
  AdvanceResult Advance(double t_out, double t_stop) override;
  double Time() const override { return t_; }
  std::span<const double> State() const override;
  const IntegratorStats& Stats() const override { return stats_; }

 protected:
  // `restore_on_failure`: a failed Advance reports the point it started from (ARKODE 6.4
  // returns a failed stage's time with the last step's state), else the solver's last point.
  SundialsIntegrator(const SolverApi& api, const IntegratorOptions& options,
                     bool restore_on_failure);

  // --- the back-end's SUNDIALS calls, in the order Initialize makes them.
  // The solver memory for the state vector SolverState() at t0 (throws on failure).
  virtual void* Create(double t0) = 0;
  // After the error handler is attached (CVodeInit); before the user data.
  virtual void Init(double /*t0*/) {}
  // After the tolerances: anything only this solver has.
  virtual void Configure(OdeSystem& /*system*/) {}
  // Restart at (t, State()), after the counters of the old segment were banked.
  virtual void ReInit(double t) = 0;
  // Counters only this solver has, into segment (steps, rhs, error tests and g evaluations
  // are already read).
  virtual void ReadSolverStats(IntegratorStats& /*segment*/) {}
  // Number of the state's last components the solver integrates apart from the rest
  // (CVODE's quadratures), at Initialize; 0: the solver integrates the whole state.
  virtual int SolverQuadratures(const OdeSystem& /*system*/) const { return 0; }
  // The quadratures at t within the last step into q (only when SolverQuadratures() > 0).
  virtual int GetQuadratures(double /*t*/, N_Vector /*q*/) { return -1; }

  // Throws std::runtime_error naming the call (`prefix` + call) when a set-up call failed.
  void Check(int flag, const char* call) const;
  void* Memory() const { return memory_; }
  SUNContext Context() const { return context_.get(); }
  N_Vector SolverState() const { return buffer_.solver.get(); }  // the part the solver integrates
  N_Vector Quadratures() const { return buffer_.quadratures.get(); }  // or nullptr
  CallbackBridge& Bridge() { return bridge_; }
  const IntegratorOptions& Options() const { return options_; }
  // Frees the solver memory, then the back-end's objects it used (ReleaseSolverObjects).
  // A back-end's destructor calls it: the base's cannot reach the back-end's objects.
  void Release();
  virtual void ReleaseSolverObjects() {}

 private:
  // One full state vector and the N_Vectors over its two parts.
  struct StateBuffer {
    std::vector<double> x;
    VectorPtr solver;       // x[0, n - q)
    VectorPtr quadratures;  // x[n - q, n), or null
  };
  void MakeBuffer(StateBuffer& buffer, int size, int quadratures);
  void ConfigureEvents();
  void ReadSegmentStats();
  std::string SolverFailure(int flag) const;
  // y(t) within the last step into buffer (both parts).
  void Interpolate(double t, StateBuffer& buffer);
  AdvanceResult AdvanceNormal(double t_out, int& failure_flag);
  AdvanceResult AdvanceObserved(double t_out, int& failure_flag);
  void Observe(double until);
  AdvanceResult RootResult(const std::vector<int>& roots) const;
  void ResetStepping(double t);

  class DenseOutputOfStep;

  const SolverApi& api_;
  IntegratorOptions options_;
  bool restore_on_failure_;
  CallbackBridge bridge_;
  // The context outlives everything made in it.
  ContextPtr context_;
  StateBuffer buffer_;               // the state: State() and what the solver returns into
  StateBuffer scratch_;              // interpolated states for the observer
  std::vector<double> start_;        // the state at the start of Advance (restore_on_failure)
  void* memory_ = nullptr;

  std::vector<int> directions_;
  std::vector<int> roots_found_;
  bool observe_steps_ = false;  // OdeSystem::WantsSteps(): one internal step at a time
  // Stepping with the observer (see the top of this file).
  bool pending_ = false;
  double pending_time_ = 0.0;
  // A root of the last internal step was reported, and the solver has not yet searched the
  // step beyond the point it last returned.
  bool step_searched_only_to_last_return_ = false;
  double observed_until_ = 0.0;
  // t_n when buffer_'s solver part is the solution at the end of the last internal step, as
  // the solver returned it; NaN when it is anything else.
  static constexpr double kNoStepEnd = std::numeric_limits<double>::quiet_NaN();
  double solver_holds_step_end_ = kNoStepEnd;
  double t_ = 0.0;
  IntegratorStats closed_segments_;  // totals of the segments before the last (re)start
  IntegratorStats segment_;          // the current segment, read after each solver call
  IntegratorStats stats_;            // closed_segments_ + segment_
};

}  // namespace recap::integrators::internal
