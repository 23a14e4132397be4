// An ordinary differential equation with events: the only thing recap's integrators know.
//
//   x' = f(t, x),   events g_i(t, x) = 0 located in the direction d_i.
//
// The simulator (planner/) implements OdeSystem for the chaser, the target and the
// controller; the integrators know nothing of contact or phases. Typical use:
//
//   MySystem sys;                                  // implements OdeSystem
//   auto integrator = MakeIntegrator(options);     // CVODE BDF, ARKODE ERK or RK4
//   integrator->Initialize(sys, t0, x0);
//   for (;;) {
//     AdvanceResult r = integrator->Advance(t_next_output, t_hard_stop);
//     if (r.status != AdvanceStatus::kOk && r.status != AdvanceStatus::kEvent) break;
//     ... read integrator->Time(), integrator->State() ...
//     if (r.status == AdvanceStatus::kEvent) {
//       ... change discrete state of sys (which may change f, g and directions) ...
//       integrator->Restart(integrator->Time(), modified_state);
//     }
//   }
//
// Pitfalls:
// - Rhs may be called at trial states the solution never visits. Return a positive
//   value to reject such a state (the step is retried smaller), a negative one to stop.
// - Never throw from Rhs or Events: they are called from C code.
// - After an event that changes the discrete state, call Restart so that the
//   integrator forgets history built on the old right-hand side.
// - Quadratures (optional, NumQuadratures() = q > 0): the last q components of the state
//   are integrals q_j' = f_j(t, x) of the others: no derivative depends on them and they
//   feed nothing back (impulses, dissipated energy, work). Callers still see one state of
//   Size() components (State(), the observer's DenseOutput), but CVODE integrates them apart
//   from its Newton system (CVODES' quadratures, on the same steps; in the error test too
//   with IntegratorOptions::quadrature_error_control), so its linear algebra works on
//   Size() - q unknowns; ARKODE ERK and RK4 integrate the whole vector.
//   With CVODE, Rhs, Events and Jacobian then receive x with the quadratures stale (their
//   value at the last Initialize/Restart: never read them), Jacobian's J is
//   (Size() - q) x (Size() - q), and CVODE asks for the quadratures' derivative apart from
//   the rest, through QuadratureRhs.
// - ObserveSteps (optional) sees the solution between the points Advance returns: after
//   every accepted step, the part of it that belongs to the reported solution (never past
//   a located event or t_out), with the integrator's own interpolant. It is how a caller
//   finds the true maximum of a quantity rather than its value at output points. It runs
//   between steps, not inside the solver's iteration, so it may reuse the system's scratch.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace recap::integrators {

// The integrator's interpolant x(t) on the part of the last step being observed.
class DenseOutput {
 public:
  virtual ~DenseOutput() = default;
  // x(t) for t within [t0, t1] of the ObserveSteps call it was passed to.
  virtual void Evaluate(double t, std::span<double> x) const = 0;
  // The same without the quadratures (OdeSystem::NumQuadratures): the first Size() -
  // NumQuadratures() components of x(t), the same numbers as Evaluate's; the others may be
  // left as they were. Cheaper where the integrator keeps the quadratures apart (CVODE).
  virtual void EvaluateWithoutQuadratures(double t, std::span<double> x) const { Evaluate(t, x); }
};

// Which crossings of g_i through zero count: upward (-to+), downward (+to-) or both.
enum class EventDirection : int { kFalling = -1, kBoth = 0, kRising = 1 };

class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int Size() const = 0;
  // x' = f(t, x). Returns 0 on success, > 0 for a recoverable failure (retry with a
  // smaller step), < 0 for an unrecoverable one. Must not throw.
  virtual int Rhs(double t, std::span<const double> x, std::span<double> xdot) = 0;
  // Number of event functions; may change only between Initialize/Restart calls.
  virtual int NumEvents() const { return 0; }
  virtual void Events(double /*t*/, std::span<const double> /*x*/, std::span<double> /*g*/) {}
  virtual EventDirection Direction(int /*i*/) const { return EventDirection::kBoth; }
  // Observers of accepted steps (see the pitfalls above). WantsSteps() is read at
  // Initialize and Restart.
  virtual bool WantsSteps() const { return false; }
  virtual void ObserveSteps(double /*t0*/, double /*t1*/, const DenseOutput& /*x*/) {}
  // Quadratures: the last NumQuadratures() components (see the pitfalls above); 0 <=
  // NumQuadratures() < Size(), read at Initialize.
  virtual int NumQuadratures() const { return 0; }
  // The quadratures' derivative at (t, x) into the last NumQuadratures() components of xdot
  // (Size() components; the others are not read and may be left as they are). Called by
  // CVODE only, once per step attempt at its corrected state, apart from Rhs. The default
  // evaluates the whole Rhs; a system that can compute the integrands alone more cheaply
  // should. Returns like Rhs. Must not throw.
  virtual int QuadratureRhs(double t, std::span<const double> x, std::span<double> xdot) {
    return Rhs(t, x, xdot);
  }
  // Optional exact Jacobian df/dx (CVODE only), column-major, zeroed before the call:
  // Size() x Size(), or (Size() - q) x (Size() - q) without the q quadratures (whose
  // columns are zero and whose rows CVODE does not need). HasJacobian() false (the
  // default): CVODE uses difference quotients. Jacobian returns 0 on success, > 0 for a
  // recoverable failure, < 0 for an unrecoverable one.
  virtual bool HasJacobian() const { return false; }
  virtual int Jacobian(double /*t*/, std::span<const double> /*x*/,
                       Eigen::Ref<Eigen::MatrixXd> /*J*/) {
    return -1;
  }
  // Optional: pairs (i, j), i != j, of components whose derivative is another component,
  // f_i(t, x) = x_j exactly (a position and its velocity), each j not itself among the i
  // and outside the quadratures; read at Initialize. CVODE's linear solver then eliminates
  // these rows of its Newton system before factorising (a second-order system's positions).
  // A wrong pair costs Newton convergence, not accuracy: the error test still holds.
  using KinematicPair = std::pair<int, int>;
  virtual std::vector<KinematicPair> KinematicPairs() const { return {}; }
};

}  // namespace recap::integrators
