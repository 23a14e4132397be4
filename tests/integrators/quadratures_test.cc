// Quadratures (OdeSystem::NumQuadratures): the last components of the state are integrals of
// the others. CVODE integrates them apart from its Newton system (CVODES' quadratures), ARKODE
// ERK and RK4 with the rest; every integrator returns one state vector with them, through
// State() and the observer's dense output, across events and restarts.
#include <array>
#include <bit>
#include <cstdint>
#include <memory>

#include "integrator_test_support.h"

namespace recap::integrators::test {
namespace {

TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

// x' = -k x with the quadratures q0' = x and q1' = x^2: from x(t0) = x0, q(t0) = Q,
//   x = x0 e^{-k s},  q0 = Q0 + x0 (1 - e^{-k s}) / k,  q1 = Q1 + x0^2 (1 - e^{-2 k s}) / (2k),
// s = t - t0. An event at x = 1/2 (falling) lets the caller kick x back to 1 and restart.
// Rhs and Events must not read the quadratures (with CVODE they are stale); this system checks
// that they stay at the value given at the last (re)start, and that CVODE's Jacobian has the
// reduced size.
class DecayWithIntegrals : public OdeSystem {
 public:
  static constexpr double kRate = 0.8;
  int Size() const override { return 3; }
  int NumQuadratures() const override { return 2; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    ++rhs_calls;
    CheckQuadraturesUnread(x);
    xdot[0] = -kRate * x[0];
    xdot[1] = x[0];
    xdot[2] = x[0] * x[0];
    return 0;
  }
  int QuadratureRhs(double, std::span<const double> x, std::span<double> xdot) override {
    ++quadrature_calls;
    CheckQuadraturesUnread(x);
    xdot[1] = x[0];
    xdot[2] = x[0] * x[0];
    return 0;
  }
  bool HasJacobian() const override { return true; }
  int Jacobian(double, std::span<const double> x, Eigen::Ref<Eigen::MatrixXd> J) override {
    jacobian_rows = static_cast<int>(J.rows());
    J(0, 0) = -kRate;
    if (J.rows() == 3) {  // the full one (CVODE asks for the 1 x 1 block only)
      J(1, 0) = 1.0;
      J(2, 0) = 2.0 * x[0];
    }
    return 0;
  }
  int NumEvents() const override { return with_event ? 1 : 0; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    CheckQuadraturesUnread(x);
    g[0] = x[0] - 0.5;
  }
  EventDirection Direction(int) const override { return EventDirection::kFalling; }

  // Called at each (re)start with the state handed over, for CheckQuadraturesUnread.
  void StartedAt(std::span<const double> x) { start_q = {x[1], x[2]}; }
  // With CVODE the quadratures seen by Rhs are those of the (re)start; ERK and RK4 pass the
  // current ones, which are only checked to be finite.
  void CheckQuadraturesUnread(std::span<const double> x) {
    if (stale_expected && (x[1] != start_q[0] || x[2] != start_q[1])) ++fresh_quadratures_seen;
  }

  static std::array<double, 3> Exact(double s, double x0, double q0, double q1) {
    const double e = std::exp(-kRate * s);
    return {x0 * e, q0 + x0 * (1.0 - e) / kRate, q1 + x0 * x0 * (1.0 - e * e) / (2.0 * kRate)};
  }

  bool with_event = false;
  bool stale_expected = false;
  std::array<double, 2> start_q{0.0, 0.0};
  long rhs_calls = 0;
  long quadrature_calls = 0;
  long fresh_quadratures_seen = 0;
  int jacobian_rows = 0;
};

template <typename Traits>
void ExpectState(const Integrator& integrator, const std::array<double, 3>& exact, double tol) {
  const std::span<const double> x = integrator.State();
  ASSERT_EQ(x.size(), 3u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(x[i], exact[i], tol) << Traits::kName << " component " << i;
}

TYPED_TEST(IntegratorTest, QuadraturesOfADecayMatchTheirClosedForm) {
  DecayWithIntegrals system;
  system.stale_expected = TypeParam::kKind == IntegratorKind::kCvodeBdf;
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[3] = {1.0, 0.0, 0.0};
  system.StartedAt(x0);
  integrator->Initialize(system, 0.0, x0);
  for (const double t : {0.5, 1.7, 3.0}) {
    const AdvanceResult r = integrator->Advance(t, 3.0);
    ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
    // q0(3) = (1 - e^{-kT}) / k: the integral of the decay, here 1.1399...
    ExpectState<TypeParam>(*integrator, DecayWithIntegrals::Exact(t, 1.0, 0.0, 0.0), 1e-8);
  }
  EXPECT_EQ(system.fresh_quadratures_seen, 0);
  if (TypeParam::kKind == IntegratorKind::kCvodeBdf) {
    // Apart from the Newton system: their own right-hand side, a 1 x 1 Jacobian.
    EXPECT_GT(system.quadrature_calls, 0);
    EXPECT_EQ(integrator->Stats().quadrature_evaluations, system.quadrature_calls);
    EXPECT_EQ(system.jacobian_rows, 1);
  } else {
    EXPECT_EQ(system.quadrature_calls, 0);  // integrated with the rest
    EXPECT_EQ(integrator->Stats().quadrature_evaluations, 0);
  }
  EXPECT_EQ(integrator->Stats().rhs_evaluations, system.rhs_calls);
}

// The quadratures follow the tolerance: tightening it tightens them, with CVODE's error test
// on them (quadrature_error_control) or without (they ride on the state's steps).
TYPED_TEST(IntegratorTest, QuadratureErrorFallsWithTheTolerance) {
  for (const bool control : {false, true}) {
  double error[2];
  for (int k = 0; k < 2; ++k) {
    DecayWithIntegrals system;
    IntegratorOptions options =
        k == 0 ? TypeParam::WithTolerance(1e-5) : TypeParam::WithTolerance(1e-9);
    options.quadrature_error_control = control;
    auto integrator = MakeIntegrator(options);
    const double x0[3] = {1.0, 0.0, 0.0};
    integrator->Initialize(system, 0.0, x0);
    ASSERT_EQ(integrator->Advance(3.0, 3.0).status, AdvanceStatus::kOk);
    const auto exact = DecayWithIntegrals::Exact(3.0, 1.0, 0.0, 0.0);
    error[k] =
        std::abs(integrator->State()[1] - exact[1]) + std::abs(integrator->State()[2] - exact[2]);
  }
  if (TypeParam::kFixedStep) {
    EXPECT_LT(error[1], 1e-10);  // RK4 at its default step, whatever the tolerance
  } else {
    EXPECT_LT(error[0], 1e-3) << "error control " << control;
    EXPECT_LT(error[1], 1e-7) << "error control " << control;
    EXPECT_LT(error[1], 1e-2 * error[0]) << "error control " << control;
  }
  }
}

TYPED_TEST(IntegratorTest, QuadraturesContinueAcrossEventsAndRestarts) {
  DecayWithIntegrals system;
  system.with_event = true;
  system.stale_expected = TypeParam::kKind == IntegratorKind::kCvodeBdf;
  auto integrator = MakeIntegrator(TypeParam::Tight());
  const double x0[3] = {1.0, 0.0, 0.0};
  system.StartedAt(x0);
  integrator->Initialize(system, 0.0, x0);
  // Each time x falls to 1/2 (every ln 2 / k s) it is kicked back to 1; the integrals go on.
  const double period = std::log(2.0) / DecayWithIntegrals::kRate;
  const double t_end = 3.0;
  int events = 0;
  double t_last = 0.0;
  std::array<double, 3> at_last{1.0, 0.0, 0.0};
  while (integrator->Time() < t_end) {
    const AdvanceResult r = integrator->Advance(t_end, t_end);
    ASSERT_NE(r.status, AdvanceStatus::kFailure) << r.message;
    if (r.status != AdvanceStatus::kEvent) break;
    ++events;
    const double t = integrator->Time();
    EXPECT_NEAR(t, events * period, TypeParam::kEventTimeTolerance * 100);
    // The integrals up to the event: one more segment of the closed form.
    const auto exact = DecayWithIntegrals::Exact(t - t_last, 1.0, at_last[1], at_last[2]);
    ExpectState<TypeParam>(*integrator, exact, 1e-7);
    std::vector<double> x = Copy(integrator->State());
    x[0] = 1.0;
    system.StartedAt(x);
    integrator->Restart(t, x);
    EXPECT_EQ(integrator->State()[1], x[1]);
    t_last = t;
    at_last = {1.0, x[1], x[2]};
  }
  EXPECT_EQ(events, static_cast<int>(t_end / period));
  ExpectState<TypeParam>(*integrator,
                         DecayWithIntegrals::Exact(t_end - t_last, 1.0, at_last[1], at_last[2]),
                         1e-7);
  EXPECT_EQ(system.fresh_quadratures_seen, 0);
  EXPECT_EQ(integrator->Stats().restarts, events);
}

// The observer's dense output carries the quadratures too, between the points Advance returns.
class ObservedDecay : public DecayWithIntegrals {
 public:
  bool WantsSteps() const override { return true; }
  void ObserveSteps(double t0, double t1, const DenseOutput& x) override {
    double y[3];
    for (int i = 1; i <= 3; ++i) {
      const double t = t0 + (t1 - t0) * i / 3.0;
      x.Evaluate(t, std::span<double>(y, 3));
      const auto exact = Exact(t, 1.0, 0.0, 0.0);
      for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(y[j] - exact[j]));
      ++points;
    }
  }
  double worst = 0.0;
  long points = 0;
};

// The decay from x = (1, 0, 0) to t = 3 in six Advance calls, its steps observed.
std::unique_ptr<Integrator> IntegrateObserved(DecayWithIntegrals& system,
                                              const IntegratorOptions& options) {
  auto integrator = MakeIntegrator(options);
  const double x0[3] = {1.0, 0.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  for (int k = 1; k <= 6; ++k) {
    EXPECT_EQ(integrator->Advance(0.5 * k, 3.0).status, AdvanceStatus::kOk);
  }
  return integrator;
}

TYPED_TEST(IntegratorTest, DenseOutputInterpolatesTheQuadratures) {
  ObservedDecay system;
  auto integrator = IntegrateObserved(system, TypeParam::Tight());
  EXPECT_GT(system.points, 30);
  // Interpolation within the step is of the method's order: looser than the step ends.
  EXPECT_LT(system.worst, 1e-6);
  ExpectState<TypeParam>(*integrator, DecayWithIntegrals::Exact(3.0, 1.0, 0.0, 0.0), 1e-8);
}

// Without the quadratures, the dense output gives the integrated part's numbers to the last
// bit, inside the step and at its end (where CVODE's solution is taken as the solver returned
// it instead of interpolated).
class DecayObservedWithoutQuadratures : public DecayWithIntegrals {
 public:
  bool WantsSteps() const override { return true; }
  void ObserveSteps(double t0, double t1, const DenseOutput& x) override {
    const int solved = Size() - NumQuadratures();
    for (int i = 1; i <= 3; ++i) {
      const double t = t0 + (t1 - t0) * i / 3.0;
      double full[3], part[3] = {-7.0, -7.0, -7.0};
      x.Evaluate(i == 3 ? t1 : t, std::span<double>(full, 3));
      x.EvaluateWithoutQuadratures(i == 3 ? t1 : t, std::span<double>(part, 3));
      for (int j = 0; j < solved; ++j) {
        if (std::bit_cast<std::uint64_t>(full[j]) != std::bit_cast<std::uint64_t>(part[j])) {
          ++mismatches;
        }
      }
      ++points;
    }
  }
  long mismatches = 0, points = 0;
};

TYPED_TEST(IntegratorTest, DenseOutputWithoutQuadraturesIsTheIntegratedPartToTheLastBit) {
  DecayObservedWithoutQuadratures system;
  IntegrateObserved(system, TypeParam::Tight());
  EXPECT_GT(system.points, 30);
  EXPECT_EQ(system.mismatches, 0);
}

// All of the state as quadratures leaves nothing to integrate: refused, naming the range.
class AllQuadratures : public DecayWithIntegrals {
 public:
  int NumQuadratures() const override { return 3; }
};

TYPED_TEST(IntegratorTest, RejectsAsManyQuadraturesAsComponents) {
  AllQuadratures system;
  auto integrator = MakeIntegrator(TypeParam::Options());
  const double x0[3] = {1.0, 0.0, 0.0};
  try {
    integrator->Initialize(system, 0.0, x0);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("NumQuadratures() = 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace recap::integrators::test
