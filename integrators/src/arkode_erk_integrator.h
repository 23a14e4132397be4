// ARKODE ERKStep: adaptive explicit Runge-Kutta (the default order-4 embedded table of
// ARKODE 6.4). Non-stiff comparison for CVODE; ignores max_order and the Jacobian.
#pragma once

#include <memory>
#include <vector>

#include "recap/integrators/integrator.h"
#include "sundials_support.h"

namespace recap::integrators {

class ArkodeErkIntegrator final : public Integrator {
 public:
  explicit ArkodeErkIntegrator(const IntegratorOptions& options);
  ~ArkodeErkIntegrator() override;
  ArkodeErkIntegrator(const ArkodeErkIntegrator&) = delete;
  ArkodeErkIntegrator& operator=(const ArkodeErkIntegrator&) = delete;

  void Initialize(OdeSystem& system, double t0, std::span<const double> x0) override;
  void Restart(double t, std::span<const double> x) override;
  AdvanceResult Advance(double t_out, double t_stop) override;
  double Time() const override { return t_; }
  std::span<const double> State() const override;
  const IntegratorStats& Stats() const override { return stats_; }
  IntegratorKind Kind() const override { return IntegratorKind::kArkodeErk; }

 private:
  struct MemoryDeleter {
    void operator()(void* memory) const noexcept;
  };

  void ReleaseSolver();
  void ConfigureEvents();
  void ReadSegmentStats();
  // Throws std::runtime_error naming the call when a set-up call of ERKStep fails.
  void Check(int flag, const char* call) const;

  IntegratorOptions options_;
  internal::CallbackBridge bridge_;
  // Declaration order is destruction order reversed: the context must outlive the rest, and
  // ERKStep memory is freed before the vector it was created from.
  internal::ContextPtr context_;
  internal::VectorPtr state_;
  internal::VectorPtr start_state_;  // the state at the start of an Advance call
  std::unique_ptr<void, MemoryDeleter> memory_;

  std::vector<int> directions_;
  std::vector<int> roots_found_;
  bool observe_steps_ = false;     // OdeSystem::WantsSteps(): one internal step at a time
  internal::SteppedAdvance stepped_;
  internal::VectorPtr scratch_;    // interpolated states for the observer
  double t_ = 0.0;
  IntegratorStats closed_segments_;  // totals of the segments before the last (re)start
  IntegratorStats segment_;          // the current segment, read after each ERKStepEvolve call
  IntegratorStats stats_;            // closed_segments_ + segment_
};

}  // namespace recap::integrators
