// Restarts (continuity, statistics across segments, event sets that change) and step
// observers (the whole solution between the points Advance returns).
#include "integrator_test_support.h"

namespace recap::integrators::test {
namespace {

TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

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
    // The same steps, but not the same bits: the restarted contact segment ends about 1e-15 s
    // from the fresh one's, and the root finder's iterations near an event follow the bits.
    EXPECT_NEAR(run.stats.event_evaluations, sum.event_evaluations,
                0.01 * sum.event_evaluations);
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

// ---------------------------------------------------------------------------------------------
// Step observers (OdeSystem::ObserveSteps): the caller sees the whole solution, not only the
// points Advance returns, so a maximum between two outputs is found.

// ObservedBallWallContact (integrator_test_support.h) records what it is shown.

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
}  // namespace recap::integrators::test
