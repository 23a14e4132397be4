// The common interface of recap's integrators: CVODE BDF (stiff, the default),
// ARKODE explicit Runge-Kutta (ERKStep, non-stiff comparison) and a fixed-step RK4
// reference with event location. See ode.h for the calling pattern.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "recap/integrators/ode.h"

namespace recap::integrators {

enum class IntegratorKind { kCvodeBdf, kArkodeErk, kRk4 };

// Parses "cvode", "arkode-erk", "rk4". Throws std::invalid_argument naming the allowed values.
IntegratorKind ParseIntegratorKind(const std::string& name);
std::string ToString(IntegratorKind kind);

struct IntegratorOptions {
  IntegratorKind kind = IntegratorKind::kCvodeBdf;
  double rtol = 1e-8;
  double atol = 1e-10;
  double max_step = 0.0;   // 0: no limit
  int max_order = 5;       // CVODE BDF: 1..5
  double initial_step = 0.0;  // 0: the integrator chooses
  long max_steps = 1000000;   // per Advance call
  double rk4_step = 1e-3;     // fixed step of the RK4 reference
  double event_tolerance = 1e-12;  // RK4 event location: |t - t_root| below this
  // CVODE: use the system's own Jacobian when it has one (OdeSystem::HasJacobian); false
  // forces the difference quotients (for comparison).
  bool system_jacobian = true;
  // CVODE with the system's Jacobian: re-evaluate it at most every this many steps (a failed
  // Newton iteration and a restart still get a fresh one); 0: CVODE's default, 51. Where a
  // Jacobian costs many right-hand sides and varies slowly, more saves work; on problems
  // whose Jacobian changes fast (Robertson's) it costs steps.
  int max_steps_between_jacobians = 0;
  // CVODE with quadratures (OdeSystem::NumQuadratures): include them in the local error test
  // and the initial step (CVodeSetQuadErrCon). Off by default: they are then integrated on
  // the steps the rest of the state needs, to the same accuracy in practice (recap's energy
  // and impulses: docs/performance-history.md), while on, their own error test and step
  // estimate cost steps and changed a stiff run's events (K_n = 1e7 N/m: a first contact
  // released 3e-15 s after its onset). ARKODE ERK and RK4 integrate the quadratures with the
  // state anyway.
  bool quadrature_error_control = false;
  // Returns "" when valid, else a message naming the option, its value and the allowed range.
  std::string Validate() const;
};

// Accumulated over the whole integration, across every Restart.
struct IntegratorStats {
  long steps = 0;
  long rhs_evaluations = 0;       // including those for difference-quotient Jacobians
  long jacobian_evaluations = 0;  // difference-quotient or OdeSystem::Jacobian calls
  long error_test_failures = 0;   // CVODE: of the state or of the quadratures
  long newton_failures = 0;       // nonlinear convergence failures
  long event_evaluations = 0;     // calls of OdeSystem::Events
  long quadrature_evaluations = 0;  // CVODE: calls of OdeSystem::QuadratureRhs
  long restarts = 0;
};

enum class AdvanceStatus {
  kOk,       // reached the requested time
  kEvent,    // stopped at a located event; see AdvanceResult::events
  kFailure,  // the integrator failed; see AdvanceResult::message
};

struct AdvanceResult {
  AdvanceStatus status = AdvanceStatus::kOk;
  // For kEvent: indices of the event functions that crossed zero in their direction
  // at time(), and the sign of each crossing (+1 rising, -1 falling).
  std::vector<int> events;
  std::vector<int> signs;
  std::string message;  // for kFailure
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  // Starts a new integration of `system` from (t0, x0). Statistics are reset.
  virtual void Initialize(OdeSystem& system, double t0, std::span<const double> x0) = 0;
  // Restarts from (t, x) after a discrete change; statistics keep accumulating.
  virtual void Restart(double t, std::span<const double> x) = 0;
  // Integrates towards t_out and returns at t_out (kOk) or at the first located event
  // before it (kEvent). The integrator never steps past t_stop (>= t_out), so a
  // discontinuity at t_stop is never integrated across; pass t_stop = t_out when in doubt.
  virtual AdvanceResult Advance(double t_out, double t_stop) = 0;
  virtual double Time() const = 0;
  virtual std::span<const double> State() const = 0;
  virtual const IntegratorStats& Stats() const = 0;
  virtual IntegratorKind Kind() const = 0;
};

// Throws std::invalid_argument if the options are invalid.
std::unique_ptr<Integrator> MakeIntegrator(const IntegratorOptions& options);

// The SUNDIALS this process runs: its version, the file of the loaded CVODES library, and
// whether that is scripts/build-sundials' optimised build or Debian's unoptimised binary, for
// `recap version --build` and the bench's report.
std::string SundialsLibrary();

}  // namespace recap::integrators
