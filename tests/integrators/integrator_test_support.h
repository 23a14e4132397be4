// Shared by the integrator tests (tests/integrators/*_test.cc): the test problems with closed
// forms, the traits each integrator is run with, and the typed suite IntegratorTest that runs
// CVODE BDF, ARKODE ERK and the RK4 reference through the same checks. The fixture lives in a
// named namespace so that every test file adds to the same suite.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "recap/integrators/integrator.h"

namespace recap::integrators::test {

using Eigen::Vector2d;

// ---------------------------------------------------------------------------------------------
// Test problems.

// q'' = -w^2 q: q(t) = q0 cos(wt) + (v0/w) sin(wt).
class HarmonicOscillator : public OdeSystem {
 public:
  explicit HarmonicOscillator(double w) : w_(w) {}
  int Size() const override { return 2; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    xdot[0] = x[1];
    xdot[1] = -w_ * w_ * x[0];
    return 0;
  }
  Vector2d Exact(double t, double q0, double v0) const {
    return {q0 * std::cos(w_ * t) + v0 / w_ * std::sin(w_ * t),
            -q0 * w_ * std::sin(w_ * t) + v0 * std::cos(w_ * t)};
  }

 protected:
  double w_;
};

// The oscillator with q as event function three times: both directions, rising, falling.
class OscillatorZeroCrossings : public HarmonicOscillator {
 public:
  using HarmonicOscillator::HarmonicOscillator;
  int NumEvents() const override { return 3; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    g[0] = g[1] = g[2] = x[0];
  }
  EventDirection Direction(int i) const override {
    static constexpr EventDirection kDirections[] = {EventDirection::kBoth, EventDirection::kRising,
                                                     EventDirection::kFalling};
    return kDirections[i];
  }
};

// Robertson's chemical kinetics, the classic stiff test (Hairer & Wanner, Solving ODEs II).
class Robertson : public OdeSystem {
 public:
  explicit Robertson(bool analytic_jacobian = false) : analytic_jacobian_(analytic_jacobian) {}
  int Size() const override { return 3; }
  int Rhs(double, std::span<const double> y, std::span<double> ydot) override {
    ++rhs_calls;
    ydot[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
    ydot[2] = 3e7 * y[1] * y[1];
    ydot[1] = -ydot[0] - ydot[2];
    return 0;
  }
  bool HasJacobian() const override { return analytic_jacobian_; }
  int Jacobian(double, std::span<const double> y, Eigen::Ref<Eigen::MatrixXd> J) override {
    ++jacobian_calls;
    J << -0.04, 1e4 * y[2], 1e4 * y[1],               //
        0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1],  //
        0.0, 6e7 * y[1], 0.0;
    return 0;
  }
  long rhs_calls = 0;
  long jacobian_calls = 0;

 private:
  bool analytic_jacobian_;
};

// Published solution at t = 40 (SUNDIALS cvRoberts_dns answer file; Hairer & Wanner).
constexpr double kRobertsonAt40[3] = {7.158271e-01, 9.185535e-06, 2.841638e-01};

// A ball of mass m flies at v0 towards a wall at distance d0 through a linear drag
// (x'' = -b x'), then touches it: penetration delta = x - d0 >= 0 feels the linear spring-damper
// m delta'' = -(K delta + C delta'). The discrete contact flag is switched by the events:
// onset is delta rising through 0, release delta falling through 0.
//
// Closed forms: onset t1 = -ln(1 - b d0 / v0) / b at speed v1 = v0 - b d0; during contact
// delta(t) = (v1 / wd) exp(-zeta wn (t - t1)) sin(wd (t - t1)), so release is at
// t2 = t1 + pi / wd with speed -v1 exp(-zeta wn pi / wd): restitution exp(-zeta pi/sqrt(1-zeta^2)).
class BallWallContact : public OdeSystem {
 public:
  static constexpr double kMass = 1.0, kStiffness = 1e4, kDamping = 20.0;  // zeta = 0.1
  static constexpr double kDrag = 2.0, kWall = 0.1, kSpeed = 1.0;

  int Size() const override { return 2; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    ++rhs_calls;
    xdot[0] = x[1];
    xdot[1] = in_contact ? -(kStiffness * (x[0] - kWall) + kDamping * x[1]) / kMass : -kDrag * x[1];
    return 0;
  }
  int NumEvents() const override { return 1; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    ++event_calls;
    g[0] = x[0] - kWall;
  }
  EventDirection Direction(int) const override {
    return in_contact ? EventDirection::kFalling : EventDirection::kRising;
  }

  static double NaturalFrequency() { return std::sqrt(kStiffness / kMass); }
  static double DampingRatio() { return kDamping / (2.0 * std::sqrt(kStiffness * kMass)); }
  static double DampedFrequency() {
    return NaturalFrequency() * std::sqrt(1.0 - DampingRatio() * DampingRatio());
  }
  static double OnsetTime() { return -std::log(1.0 - kDrag * kWall / kSpeed) / kDrag; }
  static double ImpactSpeed() { return kSpeed - kDrag * kWall; }
  static double ReleaseTime() { return OnsetTime() + std::numbers::pi / DampedFrequency(); }
  static double Restitution() {
    const double zeta = DampingRatio();
    return std::exp(-zeta * std::numbers::pi / std::sqrt(1.0 - zeta * zeta));
  }
  // Free flight back from the wall after release.
  static Vector2d ExactAfterRelease(double t) {
    const double v2 = -ImpactSpeed() * Restitution();
    const double decay = std::exp(-kDrag * (t - ReleaseTime()));
    return {kWall + v2 / kDrag * (1.0 - decay), v2 * decay};
  }

  bool in_contact = false;
  long rhs_calls = 0;
  long event_calls = 0;
};

// x' = -x, x(0) = 1. Rhs fails for t > t_fail: recoverably for the first `recoverable_budget`
// such calls (a transient failure, e.g. a contact solver that does not converge at a trial
// state), then with `code`. `code` = 0: no failure after the budget is spent.
class FailingDecay : public OdeSystem {
 public:
  int Size() const override { return 1; }
  int Rhs(double t, std::span<const double> x, std::span<double> xdot) override {
    if (t > t_fail) {
      if (throw_instead) throw std::runtime_error("contact solver exploded");
      if (recoverable_budget > 0) {
        --recoverable_budget;
        ++rejections;
        return 1;
      }
      if (code != 0) return code;
      if (nan_instead) {
        xdot[0] = std::numeric_limits<double>::quiet_NaN();
        return 0;
      }
    }
    xdot[0] = -x[0];
    return 0;
  }

  double t_fail = 0.5;
  int recoverable_budget = 0;
  int code = 0;
  bool throw_instead = false;
  bool nan_instead = false;
  int rejections = 0;
};

// x' = 1. The event set changes at each restart: phase 0 has g0 = x - 1; phase 1 adds
// g1 = x - 2.5 (g0 is zero at the restart and must not fire); phase 2 has none.
class ChangingEvents : public OdeSystem {
 public:
  int Size() const override { return 1; }
  int Rhs(double, std::span<const double>, std::span<double> xdot) override {
    xdot[0] = 1.0;
    return 0;
  }
  int NumEvents() const override { return phase == 0 ? 1 : phase == 1 ? 2 : 0; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    g[0] = x[0] - 1.0;
    if (phase == 1) g[1] = x[0] - 2.5;
  }
  EventDirection Direction(int) const override { return EventDirection::kRising; }
  int phase = 0;
};

// x' = cos t, whose Rhs refuses to be evaluated beyond `limit` (a discontinuity there).
class GuardedSine : public OdeSystem {
 public:
  int Size() const override { return 1; }
  int Rhs(double t, std::span<const double>, std::span<double> xdot) override {
    max_t_seen = std::max(max_t_seen, t);
    if (t > limit) return -1;
    xdot[0] = std::cos(t);
    return 0;
  }
  double limit = 1.0;
  double max_t_seen = -1.0;
};

// ---------------------------------------------------------------------------------------------
// Step observers (OdeSystem::ObserveSteps): the caller sees the whole solution, not only the
// points Advance returns, so a maximum between two outputs is found.

// The contact ball, observed: the observed intervals tile [0, t] without gaps or overlaps,
// never run past a located event or t_out, and the interpolant they offer is the solution.
class ObservedBallWallContact : public BallWallContact {
 public:
  bool WantsSteps() const override { return true; }
  void ObserveSteps(double t0, double t1, const DenseOutput& x) override {
    if (!intervals.empty()) {
      EXPECT_EQ(t0, intervals.back().second);
    }
    EXPECT_LT(t0, t1);
    intervals.emplace_back(t0, t1);
    double y[2];
    for (int i = 0; i <= 4; ++i) {
      const double t = t0 + (t1 - t0) * i / 4.0;
      x.Evaluate(t, std::span<double>(y, 2));
      if (in_contact) max_penetration = std::max(max_penetration, y[0] - kWall);
    }
  }
  std::vector<std::pair<double, double>> intervals;
  double max_penetration = 0.0;
};

// ---------------------------------------------------------------------------------------------
// Traits: the options each integrator is run with.

// The options of an adaptive integrator (CVODE and ARKODE share them).
template <typename Self>
struct AdaptiveOptions {
  static IntegratorOptions Options() {
    IntegratorOptions o;
    o.kind = Self::kKind;
    return o;
  }
  static IntegratorOptions WithTolerance(double rtol) {
    IntegratorOptions o = Options();
    o.rtol = rtol;
    o.atol = rtol * 1e-2;
    return o;
  }
  static IntegratorOptions Tight() { return WithTolerance(1e-12); }
  static IntegratorOptions Stiff() { return WithTolerance(1e-6); }
};

struct CvodeTraits : AdaptiveOptions<CvodeTraits> {
  static constexpr IntegratorKind kKind = IntegratorKind::kCvodeBdf;
  static constexpr const char* kName = "Cvode";
  static constexpr bool kFixedStep = false;
  static constexpr bool kRetriesRecoverableRhsFailure = true;
  static constexpr double kEventTimeTolerance = 1e-9;  // s, at Tight()
  // CVodeReInit leaves nothing of the previous segment: a restart costs a fresh start.
  static constexpr bool kRestartIsAFreshStart = true;
};

struct ArkodeErkTraits : AdaptiveOptions<ArkodeErkTraits> {
  static constexpr IntegratorKind kKind = IntegratorKind::kArkodeErk;
  static constexpr const char* kName = "ArkodeErk";
  static constexpr bool kFixedStep = false;
  // ERKStep 6.4 treats any Rhs failure as unrecoverable: it has no step retry for them.
  static constexpr bool kRetriesRecoverableRhsFailure = false;
  static constexpr double kEventTimeTolerance = 1e-8;
  // ERKStepReInit does not reproduce a fresh ERKStepCreate step for step (about one step in
  // 2500 differs on the contact problem).
  static constexpr bool kRestartIsAFreshStart = false;
};

struct Rk4Traits {
  static constexpr IntegratorKind kKind = IntegratorKind::kRk4;
  static constexpr const char* kName = "Rk4";
  static constexpr bool kFixedStep = true;
  static constexpr bool kRetriesRecoverableRhsFailure = true;  // by halving the step
  static IntegratorOptions Options() {
    IntegratorOptions o;
    o.kind = kKind;
    return o;
  }
  static IntegratorOptions WithStep(double h) {
    IntegratorOptions o = Options();
    o.rk4_step = h;
    return o;
  }
  // Tolerances mean nothing to a fixed step: the default step for the generic tests.
  static IntegratorOptions WithTolerance(double) { return WithStep(1e-3); }
  static IntegratorOptions Tight() { return WithStep(1e-4); }
  // Stable for Robertson's fastest mode (|lambda| ~ 3.5e3 s^-1 needs h < 2.78 / |lambda|).
  static IntegratorOptions Stiff() { return WithStep(2e-4); }
  static constexpr double kEventTimeTolerance = 1e-8;
  static constexpr bool kRestartIsAFreshStart = true;
};

template <typename Traits>
class IntegratorTest : public ::testing::Test {};

class TraitsName {
 public:
  template <typename T>
  static std::string GetName(int) {
    return T::kName;
  }
};

using Implementations = ::testing::Types<CvodeTraits, ArkodeErkTraits, Rk4Traits>;

inline std::vector<double> Copy(std::span<const double> x) { return {x.begin(), x.end()}; }

inline double StateError(const Integrator& integrator, const Vector2d& exact) {
  std::span<const double> x = integrator.State();
  return std::hypot(x[0] - exact[0], x[1] - exact[1]);
}

// Error at t = 10 of the oscillator w = 2, from (1, 0.5): five periods and a bit.
inline double OscillatorError(const IntegratorOptions& options, long* steps = nullptr) {
  HarmonicOscillator system(2.0);
  auto integrator = MakeIntegrator(options);
  const double x0[2] = {1.0, 0.5};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(10.0, 10.0);
  EXPECT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  if (steps != nullptr) *steps = integrator->Stats().steps;
  return StateError(*integrator, system.Exact(10.0, 1.0, 0.5));
}

// ---------------------------------------------------------------------------------------------
// Stiffness.
inline long RobertsonSteps(const IntegratorOptions& options, Robertson& system) {
  auto integrator = MakeIntegrator(options);
  const double y0[3] = {1.0, 0.0, 0.0};
  integrator->Initialize(system, 0.0, y0);
  const AdvanceResult r = integrator->Advance(40.0, 40.0);
  EXPECT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  std::span<const double> y = integrator->State();
  // The reference has 7 digits; rtol = 1e-6 allows a global error of some 1e-6.
  EXPECT_NEAR(y[0], kRobertsonAt40[0], 1e-5);
  EXPECT_NEAR(y[1], kRobertsonAt40[1], 1e-9);
  EXPECT_NEAR(y[2], kRobertsonAt40[2], 1e-5);
  EXPECT_NEAR(y[0] + y[1] + y[2], 1.0, 1e-9);  // linear invariant, kept by every method here
  return integrator->Stats().steps;
}

// ---------------------------------------------------------------------------------------------
// Events and restarts on the ball-wall contact.

struct ContactRun {
  std::vector<double> event_times;
  std::vector<int> event_signs;
  std::vector<std::vector<double>> states_at_events;
  std::vector<IntegratorStats> stats_at_events;
  std::vector<double> restart_time_error;   // Time() after Restart minus event time
  std::vector<double> restart_state_error;  // max |State() after Restart - state at event|
  std::vector<double> release_velocity;
  Vector2d final_state = Vector2d::Zero();
  IntegratorStats stats;
  long rhs_calls = 0;
  long event_calls = 0;
  std::string failure;
};

// Simulates to t_end with outputs every 0.01 s, switching the contact flag at each event.
inline ContactRun RunContact(const IntegratorOptions& options, double t_end = 0.3) {
  BallWallContact system;
  auto integrator = MakeIntegrator(options);
  const double x0[2] = {0.0, BallWallContact::kSpeed};
  integrator->Initialize(system, 0.0, x0);
  ContactRun run;
  double t_next = 0.01;
  while (integrator->Time() < t_end) {
    const AdvanceResult r = integrator->Advance(std::min(t_next, t_end), t_end);
    if (r.status == AdvanceStatus::kFailure) {
      run.failure = r.message;
      break;
    }
    if (r.status == AdvanceStatus::kEvent) {
      EXPECT_EQ(r.events, std::vector<int>{0});
      run.event_times.push_back(integrator->Time());
      run.event_signs.push_back(r.signs.at(0));
      run.states_at_events.push_back(Copy(integrator->State()));
      run.stats_at_events.push_back(integrator->Stats());
      system.in_contact = !system.in_contact;
      const std::vector<double> x = Copy(integrator->State());
      const double t = integrator->Time();
      integrator->Restart(t, x);
      run.restart_time_error.push_back(integrator->Time() - t);
      double worst = 0.0;
      for (int i = 0; i < 2; ++i) worst = std::max(worst, std::abs(integrator->State()[i] - x[i]));
      run.restart_state_error.push_back(worst);
      if (!system.in_contact) run.release_velocity.push_back(x[1]);
      continue;
    }
    if (integrator->Time() >= t_next) t_next += 0.01;
  }
  run.final_state = Vector2d(integrator->State()[0], integrator->State()[1]);
  run.stats = integrator->Stats();
  run.rhs_calls = system.rhs_calls;
  run.event_calls = system.event_calls;
  return run;
}

}  // namespace recap::integrators::test
