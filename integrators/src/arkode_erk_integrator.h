// ARKODE ERKStep: adaptive explicit Runge-Kutta (the default order-4 embedded table of
// ARKODE 6.4). Non-stiff comparison for CVODE; ignores max_order and the Jacobian, and
// integrates quadratures (OdeSystem::NumQuadratures) with the rest of the state. The shared
// shape (state, events, statistics, stepping) is SundialsIntegrator's; this adds ERKStep's
// calls.
#pragma once

#include "recap/integrators/integrator.h"
#include "sundials_integrator.h"

namespace recap::integrators {

class ArkodeErkIntegrator final : public internal::SundialsIntegrator {
 public:
  explicit ArkodeErkIntegrator(const IntegratorOptions& options);
  ~ArkodeErkIntegrator() override { Release(); }
  IntegratorKind Kind() const override { return IntegratorKind::kArkodeErk; }

 private:
  void* Create(double t0) override;
  void ReInit(double t) override;
};

}  // namespace recap::integrators
