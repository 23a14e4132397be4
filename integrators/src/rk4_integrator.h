// Fixed-step classic Runge-Kutta (order 4): the reference the adaptive integrators are checked
// against. Steps of options.rk4_step from each (re)start; only the step that reaches t_stop is
// shortened to land on it exactly. Output at t_out and event roots use the cubic Hermite
// interpolant of the step (states and derivatives at both ends, O(h^4) like RK4 itself).
//
// Event location, per Advance:
//   for each piece (t_, t_end] of the current step, t_end = min(step end, t_out):
//     g_end = g(t_end, x(t_end))
//     crossed = { i : g_i(t_) != 0 and g_i went to the other sign (or to 0) in its direction }
//     if crossed is empty: t_ = t_end, continue
//     b = t_end; for i in crossed: if g_i(b) still crossed, shrink [t_, b] onto the root of
//       g_i by the Illinois method until b - a <= event_tolerance
//     report (b, x(b)) and every i that has crossed at b
// A g_i exactly zero at t_ (just after a restart at its root) is not a crossing until it has
// moved away from zero, as in CVODE.
//
// A recoverable Rhs failure (> 0) halves the step, up to kMaxStepHalvings times.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common.h"
#include "recap/integrators/integrator.h"

namespace recap::integrators {

class Rk4Integrator final : public Integrator {
 public:
  explicit Rk4Integrator(const IntegratorOptions& options) : options_(options) {}

  void Initialize(OdeSystem& system, double t0, std::span<const double> x0) override;
  void Restart(double t, std::span<const double> x) override;
  AdvanceResult Advance(double t_out, double t_stop) override;
  double Time() const override { return t_; }
  std::span<const double> State() const override {
    return {x_.data(), static_cast<std::size_t>(x_.size())};
  }
  const IntegratorStats& Stats() const override { return stats_; }
  IntegratorKind Kind() const override { return IntegratorKind::kRk4; }

  static constexpr int kMaxStepHalvings = 20;

 private:
  void StartSegment(double t, std::span<const double> x);
  // Advances the step [ta_, tb_] by one RK4 step, never beyond t_stop. "" or the failure.
  std::string TakeStep(double t_stop);
  // Classic RK4 from (t, xa_, fa_) over h = t_next - t into xb_, and fb_ = f(t_next, xb_).
  // Returns 0, or the first non-zero Rhs code.
  int RkStep(double t, double t_next);
  void Interpolate(double t, Eigen::VectorXd& x) const;
  // Hands [t0, t1] of the current step to OdeSystem::ObserveSteps, if the system wants it.
  void Observe(double t0, double t1);
  // Events at (t, x) into g; false (message in errors_) on failure.
  bool EvaluateEvents(double t, const Eigen::VectorXd& x, Eigen::VectorXd& g);
  bool Crossed(int i, const Eigen::VectorXd& g_lo, const Eigen::VectorXd& g_hi) const;
  // Shrinks (a, b] onto the root of g_i; updates b, x_b_ and g_b_. "" or the failure.
  std::string LocateRoot(int i, double a, double& b);

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;
  internal::CallbackErrors errors_;
  int num_events_ = 0;
  std::vector<EventDirection> directions_;
  bool start_pending_ = false;  // g and f at the segment start are evaluated lazily

  // The last step [ta_, tb_]: states and derivatives at both ends (the Hermite data).
  double ta_ = 0.0, tb_ = 0.0;
  Eigen::VectorXd xa_, fa_, xb_, fb_;
  bool fb_valid_ = false;
  // The reported point, ta_ <= t_ <= tb_, and the events there.
  double t_ = 0.0;
  Eigen::VectorXd x_, g_;
  // Scratch, sized once per segment so that Advance does not allocate.
  Eigen::VectorXd k2_, k3_, k4_, stage_, x_end_, g_end_, x_b_, g_b_, x_c_, g_c_;
  mutable Eigen::VectorXd x_observed_;
  bool observe_steps_ = false;

  IntegratorStats stats_;
};

}  // namespace recap::integrators
