// CVODE BDF (variable order 1..max_order) with Newton iteration and a dense direct linear
// solver; difference-quotient Jacobian unless OdeSystem::HasJacobian().
#pragma once

#include <memory>
#include <vector>

#include "recap/integrators/integrator.h"
#include "sundials_support.h"

namespace recap::integrators {

class CvodeIntegrator final : public Integrator {
 public:
  explicit CvodeIntegrator(const IntegratorOptions& options);
  ~CvodeIntegrator() override;
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  void Initialize(OdeSystem& system, double t0, std::span<const double> x0) override;
  void Restart(double t, std::span<const double> x) override;
  AdvanceResult Advance(double t_out, double t_stop) override;
  double Time() const override { return t_; }
  std::span<const double> State() const override;
  const IntegratorStats& Stats() const override { return stats_; }
  IntegratorKind Kind() const override { return IntegratorKind::kCvodeBdf; }

 private:
  struct MemoryDeleter {
    void operator()(void* memory) const noexcept;
  };

  void ReleaseSolver();
  void ConfigureEvents();
  void ReadSegmentStats();
  AdvanceResult AdvanceObserved(double t_out);
  AdvanceResult RootResult();
  // Throws std::runtime_error naming the call when a set-up call of CVODE fails.
  void Check(int flag, const char* call) const;

  IntegratorOptions options_;
  internal::CallbackBridge bridge_;
  // Declaration order is destruction order reversed: the context must outlive the rest, and
  // CVODE memory is freed before the linear solver and matrix it uses.
  internal::ContextPtr context_;
  internal::VectorPtr state_;
  internal::MatrixPtr matrix_;
  internal::LinearSolverPtr linear_solver_;
  std::unique_ptr<void, MemoryDeleter> memory_;

  std::vector<int> directions_;
  std::vector<int> roots_found_;
  bool observe_steps_ = false;     // OdeSystem::WantsSteps(): one internal step at a time
  internal::SteppedAdvance stepped_;
  internal::VectorPtr scratch_;    // interpolated states for the observer
  double t_ = 0.0;
  IntegratorStats closed_segments_;  // totals of the segments before the last (re)start
  IntegratorStats segment_;          // the current segment, read after each CVode call
  IntegratorStats stats_;            // closed_segments_ + segment_
};

}  // namespace recap::integrators
