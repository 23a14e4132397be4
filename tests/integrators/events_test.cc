// Event location on the ball-wall contact with closed-form onset and release, event
// directions, and exact output and stop times.
#include <algorithm>
#include <utility>
#include <vector>

#include "integrator_test_support.h"

namespace recap::integrators::test {
namespace {

TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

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

// x' = 1 crosses 0.30, 0.31 and 0.33 within what an adaptive method takes as one step, with
// output times every 0.02 s between them: a run (like planner/'s) asks for the next output
// time again after each event, and must get every event and output time in time order. With
// a step observer the SUNDIALS integrators used to interpolate to the output time 0.32 right
// after the event at 0.30 and return the event at 0.31 only after it.
class CloseCrossings : public OdeSystem {
 public:
  explicit CloseCrossings(bool observe) : observe_(observe) {}
  int Size() const override { return 1; }
  int Rhs(double, std::span<const double>, std::span<double> xdot) override {
    xdot[0] = 1.0;
    return 0;
  }
  int NumEvents() const override { return 3; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    g[0] = x[0] - 0.30;
    g[1] = x[0] - 0.31;
    g[2] = x[0] - 0.33;
  }
  bool WantsSteps() const override { return observe_; }
  void ObserveSteps(double t0, double t1, const DenseOutput&) override {
    observed.emplace_back(t0, t1);
  }
  std::vector<std::pair<double, double>> observed;

 private:
  bool observe_;
};

TYPED_TEST(IntegratorTest, EventsAndOutputTimesComeInTimeOrderWithOrWithoutAStepObserver) {
  for (const bool observe : {false, true}) {
    SCOPED_TRACE(observe ? "with a step observer" : "without");
    CloseCrossings system(observe);
    auto integrator = MakeIntegrator(TypeParam::Tight());
    const double x0[1] = {0.0};
    integrator->Initialize(system, 0.0, x0);
    std::vector<double> times, event_times;
    for (int k = 1; k <= 25;) {
      const double t_out = 0.02 * k;
      const AdvanceResult r = integrator->Advance(t_out, 0.5);
      ASSERT_NE(r.status, AdvanceStatus::kFailure) << r.message;
      times.push_back(integrator->Time());
      if (r.status == AdvanceStatus::kEvent) {
        event_times.push_back(integrator->Time());
        EXPECT_NEAR(integrator->State()[0], integrator->Time(), 1e-12);
      } else {
        EXPECT_EQ(integrator->Time(), t_out);
        ++k;
      }
    }
    EXPECT_TRUE(std::is_sorted(times.begin(), times.end()))
        << ::testing::PrintToString(times);
    ASSERT_EQ(event_times.size(), 3u) << ::testing::PrintToString(event_times);
    EXPECT_NEAR(event_times[0], 0.30, TypeParam::kEventTimeTolerance);
    EXPECT_NEAR(event_times[1], 0.31, TypeParam::kEventTimeTolerance);
    EXPECT_NEAR(event_times[2], 0.33, TypeParam::kEventTimeTolerance);
    // The observer saw every moment once, in order, up to the end.
    for (size_t i = 1; i < system.observed.size(); ++i)
      EXPECT_EQ(system.observed[i].first, system.observed[i - 1].second);
    if (observe) {
      ASSERT_FALSE(system.observed.empty());
      EXPECT_EQ(system.observed.back().second, 0.5);
    }
  }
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

}  // namespace
}  // namespace recap::integrators::test
