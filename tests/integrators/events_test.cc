// Event location on the ball-wall contact with closed-form onset and release, event
// directions, and exact output and stop times.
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
