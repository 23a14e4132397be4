// One typed suite runs CVODE BDF, ARKODE ERK and the RK4 reference through the same checks:
// convergence on a problem with a closed form, a stiff problem, event location on a contact
// with closed-form onset and release, restarts, and failure handling.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "recap/integrators/integrator.h"

namespace recap::integrators {
namespace {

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
// Traits: the options each integrator is run with.

struct CvodeTraits {
  static constexpr IntegratorKind kKind = IntegratorKind::kCvodeBdf;
  static constexpr const char* kName = "Cvode";
  static constexpr bool kFixedStep = false;
  static constexpr bool kRetriesRecoverableRhsFailure = true;
  static IntegratorOptions Options() {
    IntegratorOptions o;
    o.kind = kKind;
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
  static constexpr double kEventTimeTolerance = 1e-9;  // s, at Tight()
  // CVodeReInit leaves nothing of the previous segment: a restart costs a fresh start.
  static constexpr bool kRestartIsAFreshStart = true;
};

struct ArkodeErkTraits : CvodeTraits {
  static constexpr IntegratorKind kKind = IntegratorKind::kArkodeErk;
  static constexpr const char* kName = "ArkodeErk";
  // ERKStep 6.4 treats any Rhs failure as unrecoverable: it has no step retry for them.
  static constexpr bool kRetriesRecoverableRhsFailure = false;
  static IntegratorOptions Options() {
    IntegratorOptions o;
    o.kind = kKind;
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
TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

std::vector<double> Copy(std::span<const double> x) { return {x.begin(), x.end()}; }

double StateError(const Integrator& integrator, const Vector2d& exact) {
  std::span<const double> x = integrator.State();
  return std::hypot(x[0] - exact[0], x[1] - exact[1]);
}

// Error at t = 10 of the oscillator w = 2, from (1, 0.5): five periods and a bit.
double OscillatorError(const IntegratorOptions& options, long* steps = nullptr) {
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
// Convergence.

TYPED_TEST(IntegratorTest, ConvergesOnHarmonicOscillatorAtItsOrder) {
  if constexpr (TypeParam::kFixedStep) {
    // Halving h divides the global error of an order-p method by 2^p.
    std::vector<double> errors;
    for (double h : {0.04, 0.02, 0.01, 0.005}) {
      errors.push_back(OscillatorError(TypeParam::WithStep(h)));
    }
    for (std::size_t k = 1; k < errors.size(); ++k) {
      const double order = std::log2(errors[k - 1] / errors[k]);
      std::cout << "[convergence] " << TypeParam::kName << " error " << errors[k]
                << " measured order " << order << "\n";
      EXPECT_GT(order, 3.7);
      EXPECT_LT(order, 4.3);
    }
  } else {
    // Tolerance proportionality: the global error follows rtol with slope near 1.
    const double e6 = OscillatorError(TypeParam::WithTolerance(1e-6));
    const double e8 = OscillatorError(TypeParam::WithTolerance(1e-8));
    const double e10 = OscillatorError(TypeParam::WithTolerance(1e-10));
    const double e12 = OscillatorError(TypeParam::WithTolerance(1e-12));
    const double slope = std::log10(e6 / e10) / 4.0;
    std::cout << "[convergence] " << TypeParam::kName << " errors at rtol 1e-6, 1e-8, 1e-10, "
              << "1e-12: " << e6 << " " << e8 << " " << e10 << " " << e12 << "; slope " << slope
              << "\n";
    EXPECT_GT(e6, e8);
    EXPECT_GT(e8, e10);
    EXPECT_GT(e10, e12);
    EXPECT_LT(e10 * 100.0, e6);
    EXPECT_GT(slope, 0.6);
    EXPECT_LT(slope, 1.4);
    // A global error some 10-100 times rtol is normal for five periods of oscillation.
    EXPECT_LT(e12, 1e-8);
  }
}

// ---------------------------------------------------------------------------------------------
// Stiffness.

long RobertsonSteps(const IntegratorOptions& options, Robertson& system) {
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

TYPED_TEST(IntegratorTest, SolvesStiffRobertsonKineticsAndOnlyBdfDoesSoInFewSteps) {
  Robertson system;
  const long steps = RobertsonSteps(TypeParam::Stiff(), system);
  Robertson reference_system;
  const long bdf_steps = RobertsonSteps(CvodeTraits::Stiff(), reference_system);
  std::cout << "[stiff] Robertson to t = 40: " << TypeParam::kName << " " << steps
            << " steps, CVODE BDF " << bdf_steps << " steps\n";
  this->RecordProperty("robertson_steps", static_cast<int>(steps));
  if constexpr (TypeParam::kKind == IntegratorKind::kCvodeBdf) {
    EXPECT_LT(steps, 500);
  } else {
    EXPECT_GT(steps, 10 * bdf_steps);  // explicit methods are held back by stability
  }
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
ContactRun RunContact(const IntegratorOptions& options, double t_end = 0.3) {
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

TYPED_TEST(IntegratorTest, LocatesContactOnsetAndReleaseAtClosedFormTimes) {
  const ContactRun run = RunContact(TypeParam::Tight());
  ASSERT_TRUE(run.failure.empty()) << run.failure;
  ASSERT_EQ(run.event_times.size(), 2u);
  EXPECT_NEAR(run.event_times[0], BallWallContact::OnsetTime(), TypeParam::kEventTimeTolerance);
  EXPECT_NEAR(run.event_times[1], BallWallContact::ReleaseTime(), TypeParam::kEventTimeTolerance);
  EXPECT_EQ(run.event_signs, (std::vector<int>{1, -1}));  // onset rising, release falling
  std::cout << "[contact] " << TypeParam::kName << " onset error "
            << run.event_times[0] - BallWallContact::OnsetTime() << " s, release error "
            << run.event_times[1] - BallWallContact::ReleaseTime() << " s; steps "
            << run.stats.steps << ", rhs evaluations " << run.stats.rhs_evaluations
            << ", jacobian evaluations " << run.stats.jacobian_evaluations << ", event evaluations "
            << run.stats.event_evaluations << ", error test failures "
            << run.stats.error_test_failures << "\n";
  this->RecordProperty("contact_steps", static_cast<int>(run.stats.steps));
  this->RecordProperty("contact_rhs_evaluations", static_cast<int>(run.stats.rhs_evaluations));
  this->RecordProperty("contact_jacobian_evaluations",
                       static_cast<int>(run.stats.jacobian_evaluations));
}

TYPED_TEST(IntegratorTest, ContactRestitutionMatchesClosedForm) {
  const ContactRun run = RunContact(TypeParam::Tight());
  ASSERT_TRUE(run.failure.empty()) << run.failure;
  ASSERT_EQ(run.release_velocity.size(), 1u);
  const double restitution = -run.release_velocity[0] / BallWallContact::ImpactSpeed();
  std::cout << "[contact] " << TypeParam::kName << " restitution " << restitution
            << ", closed form " << BallWallContact::Restitution() << ", error "
            << restitution - BallWallContact::Restitution() << "\n";
  EXPECT_NEAR(restitution, BallWallContact::Restitution(), 1e-8);
}

TYPED_TEST(IntegratorTest, RestartAfterEventKeepsSolutionContinuous) {
  const ContactRun run = RunContact(TypeParam::Tight());
  ASSERT_TRUE(run.failure.empty()) << run.failure;
  ASSERT_EQ(run.restart_state_error.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(run.restart_time_error[k], 0.0);
    EXPECT_EQ(run.restart_state_error[k], 0.0);
  }
  // At the onset the ball is at the wall; after the whole run the state follows the closed
  // form of the return flight, so nothing was lost at either switch.
  EXPECT_NEAR(run.states_at_events[0][0], BallWallContact::kWall, 1e-9);
  EXPECT_NEAR(run.states_at_events[0][1], BallWallContact::ImpactSpeed(), 1e-8);
  const Vector2d exact = BallWallContact::ExactAfterRelease(0.3);
  EXPECT_NEAR(run.final_state[0], exact[0], 1e-8);
  EXPECT_NEAR(run.final_state[1], exact[1], 1e-7);
}

TYPED_TEST(IntegratorTest, StatisticsAccumulateAcrossRestarts) {
  const ContactRun run = RunContact(TypeParam::Tight());
  ASSERT_TRUE(run.failure.empty()) << run.failure;
  EXPECT_EQ(run.stats.restarts, 2);
  // Every call the system saw is counted, across both restarts (CVODE counts difference-
  // quotient Jacobian columns as Rhs calls, which they are).
  EXPECT_EQ(run.stats.rhs_evaluations, run.rhs_calls);
  EXPECT_EQ(run.stats.event_evaluations, run.event_calls);
  // Counters never fall back at a restart, and each segment took steps.
  ASSERT_EQ(run.stats_at_events.size(), 2u);
  EXPECT_GT(run.stats_at_events[0].steps, 0);
  EXPECT_GT(run.stats_at_events[1].steps, run.stats_at_events[0].steps);
  EXPECT_GT(run.stats.steps, run.stats_at_events[1].steps);

  // The restarted run costs what fresh integrations of its three segments cost together.
  IntegratorStats sum;
  BallWallContact system;
  std::vector<double> start = {0.0, BallWallContact::kSpeed};
  double t_start = 0.0;
  for (int segment = 0; segment < 3; ++segment) {
    auto fresh = MakeIntegrator(TypeParam::Tight());
    system.in_contact = segment == 1;
    fresh->Initialize(system, t_start, start);
    double t_next = (std::floor(t_start / 0.01) + 1.0) * 0.01;
    for (;;) {  // to the segment's event, or to the end for the last one
      const AdvanceResult r = fresh->Advance(std::min(t_next, 0.3), 0.3);
      ASSERT_NE(r.status, AdvanceStatus::kFailure) << r.message;
      if (r.status == AdvanceStatus::kEvent || fresh->Time() >= 0.3) break;
      if (fresh->Time() >= t_next) t_next += 0.01;
    }
    sum.steps += fresh->Stats().steps;
    sum.rhs_evaluations += fresh->Stats().rhs_evaluations;
    sum.event_evaluations += fresh->Stats().event_evaluations;
    if (segment < 2) {
      start = run.states_at_events[segment];
      t_start = run.event_times[segment];
    }
  }
  std::cout << "[restart] " << TypeParam::kName << " steps " << run.stats.steps
            << " vs fresh segments " << sum.steps << ", rhs " << run.stats.rhs_evaluations << " vs "
            << sum.rhs_evaluations << "\n";
  if constexpr (TypeParam::kRestartIsAFreshStart) {
    EXPECT_EQ(run.stats.steps, sum.steps);
    EXPECT_EQ(run.stats.rhs_evaluations, sum.rhs_evaluations);
    EXPECT_EQ(run.stats.event_evaluations, sum.event_evaluations);
  } else {
    EXPECT_NEAR(run.stats.steps, sum.steps, 0.01 * sum.steps);
    EXPECT_NEAR(run.stats.rhs_evaluations, sum.rhs_evaluations, 0.01 * sum.rhs_evaluations);
  }
}

TYPED_TEST(IntegratorTest, RestartAndInitializeAcceptTheIntegratorsOwnState) {
  // The simulator may pass State() straight back: the integrator must copy it out safely.
  HarmonicOscillator system(2.0);
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[2] = {1.0, 0.5};
  integrator->Initialize(system, 0.0, x0);
  ASSERT_EQ(integrator->Advance(1.0, 1.0).status, AdvanceStatus::kOk);
  const std::vector<double> before = Copy(integrator->State());
  integrator->Restart(integrator->Time(), integrator->State());
  EXPECT_EQ(Copy(integrator->State()), before);
  ASSERT_EQ(integrator->Advance(2.0, 2.0).status, AdvanceStatus::kOk);
  EXPECT_LT(StateError(*integrator, system.Exact(2.0, 1.0, 0.5)), 1e-8);

  integrator->Initialize(system, integrator->Time(), integrator->State());
  EXPECT_EQ(integrator->Stats().steps, 0);
  EXPECT_EQ(integrator->Time(), 2.0);
  ASSERT_EQ(integrator->Advance(3.0, 3.0).status, AdvanceStatus::kOk);
  EXPECT_LT(StateError(*integrator, system.Exact(3.0, 1.0, 0.5)), 1e-8);
}

TYPED_TEST(IntegratorTest, EventDirectionSelectsWhichCrossingsAreReported) {
  // q = cos(2t) crosses zero at pi/4 (falling), 3pi/4 (rising), 5pi/4 (falling) before t = 4.5.
  OscillatorZeroCrossings system(2.0);
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[2] = {1.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  std::vector<double> times;
  std::vector<std::vector<int>> events, signs;
  for (;;) {
    const AdvanceResult r = integrator->Advance(4.5, 4.5);
    ASSERT_NE(r.status, AdvanceStatus::kFailure) << r.message;
    if (r.status == AdvanceStatus::kOk) break;
    times.push_back(integrator->Time());
    events.push_back(r.events);
    signs.push_back(r.signs);  // no discrete change: continue without a restart
  }
  const double pi = std::numbers::pi;
  ASSERT_EQ(times.size(), 3u);
  EXPECT_NEAR(times[0], pi / 4, TypeParam::kEventTimeTolerance);
  EXPECT_NEAR(times[1], 3 * pi / 4, TypeParam::kEventTimeTolerance);
  EXPECT_NEAR(times[2], 5 * pi / 4, TypeParam::kEventTimeTolerance);
  EXPECT_EQ(events[0], (std::vector<int>{0, 2}));
  EXPECT_EQ(signs[0], (std::vector<int>{-1, -1}));
  EXPECT_EQ(events[1], (std::vector<int>{0, 1}));
  EXPECT_EQ(signs[1], (std::vector<int>{1, 1}));
  EXPECT_EQ(events[2], (std::vector<int>{0, 2}));
  EXPECT_EQ(signs[2], (std::vector<int>{-1, -1}));
  EXPECT_DOUBLE_EQ(integrator->Time(), 4.5);
}

TYPED_TEST(IntegratorTest, NumberOfEventFunctionsMayChangeAtRestart) {
  ChangingEvents system;
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[1] = {0.0};
  integrator->Initialize(system, 0.0, x0);

  AdvanceResult r = integrator->Advance(4.0, 4.0);
  ASSERT_EQ(r.status, AdvanceStatus::kEvent) << r.message;
  EXPECT_EQ(r.events, std::vector<int>{0});
  EXPECT_NEAR(integrator->Time(), 1.0, 1e-9);

  system.phase = 1;  // g0 sits at zero here and must not fire again
  integrator->Restart(integrator->Time(), Copy(integrator->State()));
  r = integrator->Advance(4.0, 4.0);
  ASSERT_EQ(r.status, AdvanceStatus::kEvent) << r.message;
  EXPECT_EQ(r.events, std::vector<int>{1});
  EXPECT_NEAR(integrator->Time(), 2.5, 1e-9);

  system.phase = 2;
  integrator->Restart(integrator->Time(), Copy(integrator->State()));
  r = integrator->Advance(4.0, 4.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  EXPECT_EQ(integrator->Time(), 4.0);
  EXPECT_NEAR(integrator->State()[0], 4.0, 1e-9);
  EXPECT_EQ(integrator->Stats().restarts, 2);
}

TYPED_TEST(IntegratorTest, ReturnsExactlyAtOutputTimesAndNeverEvaluatesPastStopTime) {
  GuardedSine system;
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[1] = {0.0};
  integrator->Initialize(system, 0.0, x0);
  for (int k = 1; k <= 10; ++k) {
    const double t_out = 0.1 * k;
    const AdvanceResult r = integrator->Advance(t_out, 1.0);
    ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
    EXPECT_EQ(integrator->Time(), t_out);
    EXPECT_NEAR(integrator->State()[0], std::sin(t_out), 1e-8);
  }
  EXPECT_LE(system.max_t_seen, 1.0);
  system.limit = 2.0;  // the next piece may go on to 2
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  EXPECT_NEAR(integrator->State()[0], std::sin(2.0), 1e-8);
  EXPECT_LE(system.max_t_seen, 2.0);
}

TYPED_TEST(IntegratorTest, OutputWithinRoundoffOfARestartSucceeds) {
  // An event located on an output time leaves the next t_out a rounding error away.
  HarmonicOscillator system(2.0);
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[2] = {1.0, 0.5};
  integrator->Initialize(system, 1.0, x0);
  const double t_out = std::nextafter(1.0, 2.0);
  AdvanceResult r = integrator->Advance(t_out, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  EXPECT_EQ(integrator->Time(), t_out);
  r = integrator->Advance(2.0, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  EXPECT_LT(StateError(*integrator, system.Exact(1.0, 1.0, 0.5)), 1e-8);  // Exact(t - t0)
}

// ---------------------------------------------------------------------------------------------
// Failures: always a status with a message, never an abort, an exception or stderr noise.

TYPED_TEST(IntegratorTest, RecoverableRhsFailureIsRetriedWithASmallerStep) {
  FailingDecay system;
  system.recoverable_budget = 3;
  auto integrator = MakeIntegrator(TypeParam::WithTolerance(1e-8));
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  EXPECT_GT(system.rejections, 0);
  if constexpr (TypeParam::kRetriesRecoverableRhsFailure) {
    ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
    EXPECT_EQ(system.rejections, 3);
    EXPECT_NEAR(integrator->State()[0], std::exp(-2.0), 1e-6);
  } else {
    ASSERT_EQ(r.status, AdvanceStatus::kFailure);
    std::cout << "[failure] " << TypeParam::kName << ": " << r.message << "\n";
    EXPECT_FALSE(r.message.empty());
    EXPECT_LE(integrator->Time(), 0.5);
  }
}

TYPED_TEST(IntegratorTest, UnrecoverableRhsFailureStopsWithAMessage) {
  FailingDecay system;
  system.code = -7;
  auto integrator = MakeIntegrator(TypeParam::WithTolerance(1e-8));
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  std::cout << "[failure] " << TypeParam::kName << ": " << r.message << "\n";
  EXPECT_NE(r.message.find("OdeSystem::Rhs returned -7"), std::string::npos) << r.message;
  EXPECT_LE(integrator->Time(), 0.5);
  EXPECT_NEAR(integrator->State()[0], std::exp(-integrator->Time()), 1e-6);
}

TYPED_TEST(IntegratorTest, ExceptionFromRhsBecomesAFailureNotAnUnwindThroughC) {
  FailingDecay system;
  system.throw_instead = true;
  auto integrator = MakeIntegrator(TypeParam::WithTolerance(1e-8));
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  std::cout << "[failure] " << TypeParam::kName << ": " << r.message << "\n";
  EXPECT_NE(r.message.find("contact solver exploded"), std::string::npos) << r.message;
}

TYPED_TEST(IntegratorTest, NonFiniteDerivativeEndsInFailure) {
  FailingDecay system;
  system.nan_instead = true;
  IntegratorOptions options = TypeParam::WithTolerance(1e-8);
  options.max_steps = 10000;
  auto integrator = MakeIntegrator(options);
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  std::cout << "[failure] " << TypeParam::kName << ": " << r.message << "\n";
  EXPECT_FALSE(r.message.empty());
  EXPECT_TRUE(std::isfinite(integrator->State()[0]));
}

TYPED_TEST(IntegratorTest, RejectsTimeGoingBackwardsAndUseBeforeInitialize) {
  auto integrator = MakeIntegrator(TypeParam::Options());
  AdvanceResult r = integrator->Advance(1.0, 1.0);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_FALSE(r.message.empty());

  HarmonicOscillator system(1.0);
  const double x0[2] = {1.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  r = integrator->Advance(1.0, 1.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  r = integrator->Advance(0.5, 1.0);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("before the current time"), std::string::npos) << r.message;
  r = integrator->Advance(2.0, 1.5);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("t_stop"), std::string::npos) << r.message;
  EXPECT_EQ(integrator->Time(), 1.0);

  const double wrong_size[3] = {1.0, 0.0, 0.0};
  EXPECT_THROW(integrator->Initialize(system, 0.0, wrong_size), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// CVODE only: the analytic Jacobian.

TEST(CvodeJacobianTest, RobertsonJacobianMatchesFiniteDifferences) {
  Robertson system(true);
  const double y[3] = {0.7, 2e-5, 0.3};
  Eigen::MatrixXd J(3, 3);
  ASSERT_EQ(system.Jacobian(0.0, y, J), 0);
  double f0[3], f1[3];
  system.Rhs(0.0, y, f0);
  for (int j = 0; j < 3; ++j) {
    double yp[3] = {y[0], y[1], y[2]};
    const double h = 1e-7 * std::max(std::abs(y[j]), 1e-6);
    yp[j] += h;
    system.Rhs(0.0, yp, f1);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR((f1[i] - f0[i]) / h, J(i, j), 1e-5 * std::max(1.0, std::abs(J(i, j))))
          << "J(" << i << ", " << j << ")";
    }
  }
}

TEST(CvodeJacobianTest, AnalyticJacobianReplacesDifferenceQuotients) {
  Robertson dq_system(false), analytic_system(true);
  auto dq = MakeIntegrator(CvodeTraits::Stiff());
  auto analytic = MakeIntegrator(CvodeTraits::Stiff());
  const double y0[3] = {1.0, 0.0, 0.0};
  dq->Initialize(dq_system, 0.0, y0);
  analytic->Initialize(analytic_system, 0.0, y0);
  ASSERT_EQ(dq->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  ASSERT_EQ(analytic->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(dq->State()[i], analytic->State()[i], 1e-6);
  EXPECT_EQ(dq_system.jacobian_calls, 0);
  EXPECT_GT(dq->Stats().jacobian_evaluations, 0);  // difference-quotient Jacobians
  EXPECT_GT(analytic_system.jacobian_calls, 0);
  EXPECT_EQ(analytic->Stats().jacobian_evaluations, analytic_system.jacobian_calls);
  // Rhs calls made for difference quotients are counted as evaluations too.
  EXPECT_EQ(dq->Stats().rhs_evaluations, dq_system.rhs_calls);
  EXPECT_EQ(analytic->Stats().rhs_evaluations, analytic_system.rhs_calls);
  std::cout << "[jacobian] Robertson with difference quotients: " << dq->Stats().steps << " steps, "
            << dq->Stats().rhs_evaluations << " rhs, " << dq->Stats().jacobian_evaluations
            << " jacobians; analytic: " << analytic->Stats().steps << " steps, "
            << analytic->Stats().rhs_evaluations << " rhs, "
            << analytic->Stats().jacobian_evaluations << " jacobians\n";
}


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

TYPED_TEST(IntegratorTest, StepObserverSeesTheTruePeakBetweenOutputs) {
  ObservedBallWallContact system;
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[2] = {0.0, BallWallContact::kSpeed};
  integrator->Initialize(system, 0.0, std::span<const double>(x0, 2));
  // Outputs far apart: the contact (about 31 ms) lies between two of them.
  const double t_end = 0.5;
  int events = 0;
  while (integrator->Time() < t_end) {
    const AdvanceResult r = integrator->Advance(t_end, t_end);
    ASSERT_NE(r.status, AdvanceStatus::kFailure) << r.message;
    ASSERT_FALSE(system.intervals.empty());
    EXPECT_EQ(system.intervals.back().second, integrator->Time());  // never past the point
    if (r.status == AdvanceStatus::kEvent) {
      ++events;
      system.in_contact = !system.in_contact;
      const auto x = integrator->State();
      std::vector<double> copy(x.begin(), x.end());
      integrator->Restart(integrator->Time(), copy);
    }
  }
  EXPECT_EQ(events, 2);
  EXPECT_EQ(system.intervals.front().first, 0.0);
  // Closed form: delta peaks at v1 / wd exp(-zeta wn t*) sin(wd t*), tan(wd t*) = wd/(zeta wn).
  const double wn = BallWallContact::NaturalFrequency(), wd = BallWallContact::DampedFrequency();
  const double zeta = BallWallContact::DampingRatio();
  const double t_peak = std::atan2(wd, zeta * wn) / wd;
  const double peak =
      BallWallContact::ImpactSpeed() / wd * std::exp(-zeta * wn * t_peak) * std::sin(wd * t_peak);
  EXPECT_NEAR(system.max_penetration, peak, 2e-3 * peak) << TypeParam::kName;
}

}  // namespace
}  // namespace recap::integrators
