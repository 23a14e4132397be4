// CVODE BDF (variable order 1..max_order) with Newton iteration and a dense direct linear
// solver; difference-quotient Jacobian unless OdeSystem::HasJacobian(). It is CVODES, CVODE
// with quadratures: a system's OdeSystem::NumQuadratures() last components are integrated
// apart from the Newton system (CVodeQuadInit, the same tolerances; in the error test only
// with IntegratorOptions::quadrature_error_control), so the linear algebra works on the
// others only. The shared shape
// (state, events, statistics, stepping) is SundialsIntegrator's; this adds CVODE's calls.
#pragma once

#include "recap/integrators/integrator.h"
#include "sundials_integrator.h"

namespace recap::integrators {

class CvodeIntegrator final : public internal::SundialsIntegrator {
 public:
  explicit CvodeIntegrator(const IntegratorOptions& options);
  ~CvodeIntegrator() override { Release(); }
  IntegratorKind Kind() const override { return IntegratorKind::kCvodeBdf; }

 private:
  void* Create(double t0) override;
  void Init(double t0) override;
  void Configure(OdeSystem& system) override;
  void ReInit(double t) override;
  void ReadSolverStats(IntegratorStats& segment) override;
  int SolverQuadratures(const OdeSystem& system) const override {
    return system.NumQuadratures();
  }
  int GetQuadratures(double t, N_Vector q) override;
  void ReleaseSolverObjects() override;

  // CVODE memory is freed (Release) before the linear solver and matrix it uses.
  internal::MatrixPtr matrix_;
  internal::LinearSolverPtr linear_solver_;
};

}  // namespace recap::integrators
