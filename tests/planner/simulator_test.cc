// The paper's scenario end to end (MODEL.md 7.1 and 8): capture, alternating impacts that
// damp the spin, conservation of momentum, mirror symmetry, sampled control, determinism.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "recap/dynamics/dynamics.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using testing_support::kDeg;

const RunResult& PaperRun() { return testing_support::SharedRun<PaperSimulationScenario>(); }

TEST(PaperSimulation, CapturesTheTarget) {
  const RunResult& r = PaperRun();
  ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
  // MODEL.md 7.1: an independent implementation captures at about 45.4 s; the paper's
  // stable capture is at about 44 s.
  EXPECT_NEAR(r.capture_time, 45.4, 0.5);
  EXPECT_GE(r.impacts[0] + r.impacts[1], 8);
  EXPECT_LT(std::abs(r.final_target_spin), 1.0 * kDeg);
  std::cout << HumanSummary(r);
}

TEST(PaperSimulation, ImpactsAlternateBetweenTheArmsAndEachDampsTheSpin) {
  const RunResult& r = PaperRun();
  ASSERT_GE(r.impact_log.size(), 6u);
  // The well-spaced impacts before the arms close around the slowed target.
  for (size_t i = 1; i < 6; ++i) {
    EXPECT_NE(r.impact_log[i].arm, r.impact_log[i - 1].arm) << "impact " << i;
  }
  for (const ImpactRecord& e : r.impact_log) {
    if (!std::isfinite(e.release)) continue;  // still in contact when the run ended
    EXPECT_LT(std::abs(e.spin_after), std::abs(e.spin_before)) << "impact at " << e.onset;
    EXPECT_GT(e.normal_impulse, 0.0);
  }
}

// Every impact, also the two still pressing when the capture ends the run, pushes (f_n >= 0,
// MODEL.md 4) within the friction cone (|f_t| <= mu f_n at every instant, so also for the
// integrals), and no impulse exceeds its peak force times its duration. The open ones used
// to keep the negated onset value of their quadrature (-2.35 N s).
TEST(PaperSimulation, EveryImpulseIsCompressiveWithinTheFrictionConeAndItsPeak) {
  const RunResult& r = PaperRun();
  const double mu = PaperSimulationScenario().model.contact.friction;
  int open = 0;
  for (const ImpactRecord& e : r.impact_log) {
    const double end = std::isfinite(e.release) ? e.release : r.end_time;
    open += !std::isfinite(e.release);
    EXPECT_GT(e.normal_impulse, 0.0) << "impact at " << e.onset;
    EXPECT_LE(std::abs(e.friction_impulse), mu * e.normal_impulse * (1 + 1e-9) + 1e-12)
        << "impact at " << e.onset;
    EXPECT_LE(e.normal_impulse, e.peak_force * (end - e.onset) * 1.05) << "impact at " << e.onset;
  }
  EXPECT_EQ(open, 2);  // both arms squeeze the target at capture
}

TEST(PaperSimulation, MomentumIsConservedThroughEveryImpact) {
  const RunResult& r = PaperRun();
  EXPECT_LT(r.momentum_drift_linear, 1e-9);
  EXPECT_LT(r.momentum_drift_angular, 1e-9);
  // And the chaser and target exchange momentum: the target's changes by far more.
  double max_target = 0.0;
  for (const Sample& s : r.samples) max_target = std::max(max_target, s.target_momentum.norm());
  EXPECT_GT(max_target, 1e-3);
}

TEST(PaperSimulation, FullFormulationAgreesAndItsDriftShrinksWithTolerance) {
  // Integrating the base velocity too (no momentum built in) must give the same capture, and
  // its momentum drift must be integration error: it falls as the tolerance tightens.
  SimulationOptions full;
  full.formulation = Formulation::kFull;
  full.record_samples = false;
  Scenario s = PaperSimulationScenario();
  const RunResult loose = Simulate(s, full);
  s.integrator.rtol = 1e-10;
  s.integrator.atol = 1e-12;
  const RunResult tight = Simulate(s, full);
  ASSERT_EQ(loose.outcome, Outcome::kCaptured);
  ASSERT_EQ(tight.outcome, Outcome::kCaptured);
  EXPECT_NEAR(loose.capture_time, PaperRun().capture_time, 1e-3);
  EXPECT_NEAR(tight.capture_time, PaperRun().capture_time, 1e-3);
  EXPECT_EQ(ImpactSequence(loose), ImpactSequence(PaperRun()));
  EXPECT_LT(tight.momentum_drift_linear, loose.momentum_drift_linear / 10);
  EXPECT_LT(tight.momentum_drift_angular, loose.momentum_drift_angular / 10);
  EXPECT_LT(loose.momentum_drift_linear, 1e-5);
}

TEST(PaperSimulation, CaptureTimeConvergesWithTolerance) {
  // The default tolerances give t_c within 1e-3 s of a run at rtol 1e-10.
  Scenario s = PaperSimulationScenario();
  s.integrator.rtol = 1e-10;
  s.integrator.atol = 1e-12;
  SimulationOptions o;
  o.record_samples = false;
  const RunResult tight = Simulate(s, o);
  ASSERT_EQ(tight.outcome, Outcome::kCaptured);
  EXPECT_NEAR(PaperRun().capture_time, tight.capture_time, 1e-3);
}

TEST(PaperSimulation, EnergyBalanceHoldsOverTheWholeRun) {
  // E(t) + V(t) + dissipated(t) = E(0) + V(0) + actuator work(t), at every sample; the
  // dissipation is non-negative and grows monotonically.
  const RunResult& r = PaperRun();
  const Sample& first = r.samples.front();
  const double e0 = first.kinetic_energy + first.contact_potential;
  double last = 0.0, scale = 0.0;
  for (const Sample& s : r.samples)
    scale = std::max(scale, std::abs(s.actuator_work) + s.kinetic_energy);
  for (const Sample& s : r.samples) {
    const double lhs = s.kinetic_energy + s.contact_potential + s.energy_dissipated;
    EXPECT_NEAR(lhs, e0 + s.actuator_work, 1e-6 * scale) << "t = " << s.t;
    EXPECT_GE(s.energy_dissipated, last - 1e-12);
    last = s.energy_dissipated;
  }
  EXPECT_GT(r.energy_dissipated, 0.0);
}

TEST(PaperSimulation, MirroredScenarioGivesTheMirroredResult) {
  const RunResult& r = PaperRun();
  const RunResult m = Simulate(Mirrored(PaperSimulationScenario()));
  ASSERT_EQ(m.outcome, Outcome::kCaptured) << m.message;
  EXPECT_NEAR(m.capture_time, r.capture_time, 1e-3);
  ASSERT_EQ(m.impact_log.size(), r.impact_log.size());
  for (size_t i = 0; i < r.impact_log.size(); ++i) {
    EXPECT_EQ(m.impact_log[i].arm, 1 - r.impact_log[i].arm);
    EXPECT_NEAR(m.impact_log[i].onset, r.impact_log[i].onset, 1e-3);
  }
  EXPECT_NEAR(m.final_target_spin, -r.final_target_spin, 1e-4);
}

TEST(PaperSimulation, SampledControlAt100HzCaptures) {
  Scenario s = PaperSimulationScenario();
  s.sensing.rate_hz = 100.0;
  const RunResult r = Simulate(s);
  ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
  EXPECT_NEAR(r.capture_time, PaperRun().capture_time, 10.0);
  EXPECT_LT(r.momentum_drift_linear, 1e-9);
}

TEST(PaperSimulation, SameScenarioTwiceGivesIdenticalOutputs) {
  const Scenario s = PaperSimulationScenario();
  const RunResult a = Simulate(s);
  const RunResult b = Simulate(s);
  EXPECT_EQ(TimeseriesCsv(a, s), TimeseriesCsv(b, s));
  EXPECT_EQ(EventsCsv(a), EventsCsv(b));
  EXPECT_EQ(MetricsJson(a).dump(), MetricsJson(b).dump());
}

TEST(Simulator, TargetMovingAwayEscapes) {
  Scenario s = PaperSimulationScenario();
  s.initial.target_velocity = Eigen::Vector2d(0.0, 0.3);
  s.initial.target_spin = 0.0;
  const RunResult r = Simulate(s);
  EXPECT_EQ(r.outcome, Outcome::kEscaped) << r.message;
  // Escape at |p_t - r0| = 3 m: about (3 - 1.23) / 0.3 s, later if the arms touch it.
  EXPECT_GT(r.end_time, 5.0);
}

TEST(Simulator, ShortRunTimesOut) {
  Scenario s = PaperSimulationScenario();
  s.run.t_max = 5.0;
  const RunResult r = Simulate(s);
  EXPECT_EQ(r.outcome, Outcome::kTimeout);
  EXPECT_NEAR(r.end_time, 5.0, 1e-9);
}

TEST(Simulator, IntegratorFailureIsAFaultNotACrash) {
  Scenario s = PaperSimulationScenario();
  s.integrator.max_steps = 3;  // CVODE gives up: too much work
  const RunResult r = Simulate(s);
  EXPECT_EQ(r.outcome, Outcome::kFault);
  EXPECT_NE(r.message.find("integrator"), std::string::npos) << r.message;
}

// The singularity metric (and the FAULT below capture.singular_tol) is sigma_min(J_g) at every
// output and event point; the samples' column is its running minimum. Computed here again
// from each sample's pose by an SVD of J_g (the run takes the eigenvalues of J_g J_g^T).
TEST(PaperSimulation, SmallestSingularValueIsTheRunningMinimumOfTheJacobiansSvd) {
  Scenario s = PaperSimulationScenario();
  s.run.t_max = 8.0;  // three impacts; ends at an output time
  const RunResult r = Simulate(s);
  ASSERT_EQ(r.outcome, Outcome::kTimeout);
  const dynamics::Robot& robot = s.model.robot;
  dynamics::RobotData<double> d(robot);
  dynamics::TipJacobians<double> tips;
  double running = std::numeric_limits<double>::infinity();
  for (const Sample& smp : r.samples) {
    Eigen::VectorXd q(robot.Dof());
    q << smp.base, smp.joints;
    dynamics::ForwardKinematics(robot, q, Eigen::VectorXd::Zero(robot.Dof()), d);
    dynamics::ComputeMassMatrix(robot, d);
    dynamics::ComputeTipJacobians(robot, d, tips);
    const Eigen::MatrixXd jg = tips.generalized;
    running = std::min(running, Eigen::JacobiSVD<Eigen::MatrixXd>(jg).singularValues().minCoeff());
    ASSERT_NEAR(smp.min_singular_value, running, 1e-12 * running) << "t = " << smp.t;
  }
  EXPECT_GT(running, 0.05);  // the paper's arms stay far from singular
  EXPECT_NEAR(r.min_singular_value, running, 1e-12 * running);
}

}  // namespace
}  // namespace recap::planner
