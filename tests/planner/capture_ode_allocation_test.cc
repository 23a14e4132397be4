// The capture ODE's right-hand side, exact Jacobian and event functions allocate no heap
// memory, and neither does a CVODE step of it between events (the integrator's Advance with
// the step observer of the run), nor a whole run's steps, output points and controller
// samples: every allocation in this binary (malloc, which Eigen uses, and operator new) is
// counted (allocation_counter.h).
#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "capture_ode.h"
#include "recap/integrators/integrator.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner::internal {
namespace {

struct Fixture {
  Scenario s = PaperSimulationScenario();
  CaptureController controller{s.model.robot, s.model.target.radius, s.control,
                               ApproachDirection(s)};
  DiscreteState discrete{s.model.robot.NumJoints()};
  CaptureOde ode{s, controller, Formulation::kMomentum, discrete};
  Eigen::VectorXd y;
  Fixture() {
    const dynamics::StateLayout L(s.model.robot);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(ode.FullSize());
    x.head(L.size) = InitialStateVector(s);
    ode.SetConservedMomentum(Eigen::Vector2d::Zero(), 0.0);
    ode.Compress(x, y);
  }
};

TEST(CaptureOdeAllocation, RhsJacobianAndEventsAllocateNothing) {
  Fixture f;
  const int n = f.ode.Size();
  const int m = n - f.ode.NumQuadratures();  // CVODE's Jacobian leaves out the quadratures
  Eigen::VectorXd ydot(n), g(kNumEvents);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, m);
  const test_support::AllocationCount count;
  for (int i = 0; i < 4; ++i) {
    f.discrete.force_active = {i % 2 == 1, i >= 2};
    f.discrete.controller.phase = i < 2 ? Phase::kApproach : Phase::kTrack;
    f.discrete.controller.tracking_arm = 1;
    ASSERT_EQ(f.ode.Rhs(0.0, AsSpan(f.y), AsSpan(ydot)), 0);
    ASSERT_EQ(f.ode.Jacobian(0.0, AsSpan(f.y), J), 0);
    ASSERT_EQ(f.ode.QuadratureRhs(0.0, AsSpan(f.y), AsSpan(ydot)), 0);
    f.ode.EvaluateForPeaks(AsSpan(f.y));  // reuses the quadratures' evaluation
    f.ode.Events(0.0, AsSpan(f.y), AsSpan(g));
  }
  EXPECT_EQ(count.Since(), 0);
  EXPECT_EQ(f.ode.peak_reuses(), 4);
  int* volatile probe = new int(3);  // the counter itself works
  EXPECT_GT(count.Since(), 0);
  delete probe;
}

// Between events a CVODE Advance of the capture ODE (exact Jacobian, quadratures, steps
// observed through the dense output) allocates nothing once the integrator is set up.
struct CountingObserver final : CaptureOde::StepObserver {
  explicit CountingObserver(int size) : y(Eigen::VectorXd::Zero(size)) {}
  long steps = 0;
  Eigen::VectorXd y;
  void ObserveSteps(double, double t1, const integrators::DenseOutput& x) override {
    ++steps;
    x.Evaluate(t1, AsSpan(y));
  }
};

TEST(CaptureOdeAllocation, CvodeStepsBetweenEventsAllocateNothing) {
  Fixture f;
  CountingObserver observer(f.ode.Size());
  f.ode.SetStepObserver(&observer);
  integrators::IntegratorOptions o;
  auto integrator = integrators::MakeIntegrator(o);
  integrator->Initialize(f.ode, 0.0, AsSpan(f.y));
  ASSERT_EQ(integrator->Advance(0.02, 0.02).status, integrators::AdvanceStatus::kOk);
  const test_support::AllocationCount count;
  for (int i = 2; i <= 45; ++i) {  // to 0.9 s: the first contact is at 0.98 s
    const auto r = integrator->Advance(0.02 * i, 0.02 * i);
    ASSERT_EQ(r.status, integrators::AdvanceStatus::kOk);
  }
  EXPECT_EQ(count.Since(), 0);
  EXPECT_GT(observer.steps, 10);
  EXPECT_GT(integrator->Stats().jacobian_evaluations, 0);
  EXPECT_GT(integrator->Stats().quadrature_evaluations, 0);
}

// A whole run (planner::Simulate, metrics only) allocates nothing per step, output point
// or controller sample: two runs that end at different times with no event between cost
// the same allocations (the set-up, the impact records, the result), in free flight and
// in contact, with continuous and with sampled control.
long AllocationsOfARunTo(Scenario s, double t_max) {
  s.run.t_max = t_max;
  SimulationOptions o;
  o.record_samples = false;
  const test_support::AllocationCount count;
  const RunResult r = Simulate(s, o);
  const long used = count.Since();
  EXPECT_EQ(r.outcome, Outcome::kTimeout) << r.message;
  return used;
}

TEST(CaptureRunAllocation, StepsOutputPointsAndSamplesAllocateNothing) {
  const Scenario paper = PaperSimulationScenario();
  AllocationsOfARunTo(paper, 0.1);  // the program's one-time tables (the scenario schema)
  // paper-simulation: the first contact (arm 2) from 0.979 s to 1.288 s.
  const long to_0_5 = AllocationsOfARunTo(paper, 0.5);
  EXPECT_EQ(AllocationsOfARunTo(paper, 0.9), to_0_5) << "free flight";
  const long to_1_05 = AllocationsOfARunTo(paper, 1.05);
  EXPECT_EQ(AllocationsOfARunTo(paper, 1.25), to_1_05) << "in contact";
  // Sampled control at 100 Hz with a measurement delay: a sample every 10 ms, each queued
  // until it is used.
  Scenario sampled = paper;
  sampled.sensing.rate_hz = 100.0;
  sampled.sensing.delay = 0.02;
  const long sampled_to_0_5 = AllocationsOfARunTo(sampled, 0.5);
  EXPECT_EQ(AllocationsOfARunTo(sampled, 0.9), sampled_to_0_5) << "sampled control";
}

}  // namespace
}  // namespace recap::planner::internal
