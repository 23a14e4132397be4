// The capture ODE's exact Jacobian (forward-mode Jets through the dynamics and the control
// law) against central differences of its right-hand side, at random states in and out of
// contact, in every controller phase, in both formulations; and its quadratures' own
// right-hand side (CVODE integrates them apart from the Newton system).
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <random>

#include "capture_ode.h"
#include "recap/dynamics/kinematics.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner::internal {
namespace {

struct Case {
  Phase phase;
  int tracking_arm;
  bool predict_path;
  bool continuous;
  ArmFlags contact;
};

// A random state near the paper's start: joints and velocities perturbed, the target moved
// so that the tips of the arms in `contact` penetrate it by 1-3 mm (for both arms, the
// target's radius is set so that it reaches both tips).
Eigen::VectorXd RandomFullState(Scenario& s, const ArmFlags& contact, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const dynamics::StateLayout L(s.model.robot);
  Eigen::VectorXd x = InitialStateVector(s);
  for (int i = 0; i < L.dof; ++i) x(L.q + i) += 0.05 * u(rng);
  for (int i = 0; i < L.dof; ++i) x(L.qd + i) = 0.02 * u(rng);
  for (int i = 0; i < L.joints; ++i) x(L.phi_ref + i) = x(L.q + 3 + i) + 0.01 * u(rng);
  x.segment<2>(L.target_velocity) << 0.01 * u(rng), 0.01 * u(rng);
  x(L.target_rate) = 0.2 * u(rng);
  dynamics::RobotData<double> rd(s.model.robot);
  dynamics::ForwardKinematics(s.model.robot, x.segment(L.q, L.dof), x.segment(L.qd, L.dof), rd);
  const Eigen::Vector2d mid = 0.5 * (rd.tip_position[0] + rd.tip_position[1]);
  if (contact[0] && contact[1]) {
    const double half = 0.5 * (rd.tip_position[1] - rd.tip_position[0]).norm();
    s.model.target.radius = half - s.model.robot.arms[0].tip_radius + 2e-3;
  }
  const double reach = s.model.target.radius + s.model.robot.arms[0].tip_radius;
  Eigen::Vector2d p_t = mid + Eigen::Vector2d(0.0, 0.3 + 0.02 * u(rng));  // clear of both
  if (contact[0] && contact[1]) {
    p_t = mid;  // 2 mm into both tips
  } else if (contact[0] || contact[1]) {
    const int k = contact[0] ? 0 : 1;
    const double depth = 1e-3 + 2e-3 * 0.5 * (1.0 + u(rng));
    const Eigen::Vector2d dir = Eigen::Vector2d(k == 0 ? 0.6 : -0.6, 0.8).normalized();
    p_t = rd.tip_position[k] + (reach - depth) * dir;
  }
  x.segment<2>(L.target_position) = p_t;
  Eigen::VectorXd full = Eigen::VectorXd::Zero(L.size + CaptureOde::kNumQuadratures);
  full.head(L.size) = x;
  return full;
}

class CaptureOdeJacobian : public ::testing::TestWithParam<Formulation> {};

TEST_P(CaptureOdeJacobian, MatchesCentralDifferencesInEveryPhaseInAndOutOfContact) {
  const Formulation formulation = GetParam();
  const std::vector<Case> cases = {
      {Phase::kApproach, -1, true, true, {false, false}},
      {Phase::kApproach, -1, true, true, {true, false}},
      {Phase::kImpact, -1, true, true, {true, false}},
      {Phase::kImpact, -1, true, true, {true, true}},
      {Phase::kTrack, 0, true, true, {false, false}},
      {Phase::kTrack, 1, true, true, {false, true}},
      {Phase::kTrack, 1, false, true, {false, false}},
      {Phase::kTrack, 0, true, false, {true, false}},  // sampled control: a held command
  };
  std::mt19937_64 rng(16);
  int checked = 0;
  for (const Case& c : cases) {
    for (int rep = 0; rep < 3; ++rep) {
      Scenario s = PaperSimulationScenario();
      const Eigen::VectorXd x = RandomFullState(s, c.contact, rng);
      const CaptureController controller(s.model.robot, s.model.target.radius, s.control,
                                         ApproachDirection(s));
      DiscreteState discrete(s.model.robot.NumJoints());
      discrete.force_active = c.contact;
      discrete.controller.phase = c.phase;
      discrete.controller.tracking_arm = c.tracking_arm;
      discrete.controller.predict_path = c.predict_path;
      discrete.controller.in_contact = c.contact;
      discrete.continuous = c.continuous;
      if (!c.continuous) discrete.held_rates = Eigen::VectorXd::Constant(6, 0.01);
      CaptureOde ode(s, controller, formulation, discrete);
      // The momentum the state carries (a chaser momentum of zero is not required).
      ode.SetConservedMomentum(Eigen::Vector2d(0.3, -0.2), 0.1);
      Eigen::VectorXd y;
      ode.Compress(x, y);
      const int n = ode.Size();
      // CVODE integrates the quadratures apart: its Jacobian is of the other m unknowns.
      const int m = n - ode.NumQuadratures();
      ASSERT_EQ(ode.NumQuadratures(), CaptureOde::kNumQuadratures);
      Eigen::VectorXd f0(n);
      ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(f0)), 0);
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, m);
      ASSERT_EQ(ode.Jacobian(0.0, AsSpan(y), J), 0);
      // The full one agrees with it where they overlap.
      Eigen::MatrixXd J_full = Eigen::MatrixXd::Zero(n, n);
      ASSERT_EQ(ode.Jacobian(0.0, AsSpan(y), J_full), 0);
      EXPECT_EQ((J_full.topLeftCorner(m, m) - J).cwiseAbs().maxCoeff(), 0.0);
      Eigen::MatrixXd fd(n, n);
      Eigen::VectorXd fp(n), fm(n);
      for (int i = 0; i < n; ++i) {
        const double h = 1e-6 * std::max(1.0, std::abs(y(i)));
        Eigen::VectorXd yp = y, ym = y;
        yp(i) += h;
        ym(i) -= h;
        ASSERT_EQ(ode.Rhs(0.0, AsSpan(yp), AsSpan(fp)), 0);
        ASSERT_EQ(ode.Rhs(0.0, AsSpan(ym), AsSpan(fm)), 0);
        fd.col(i) = (fp - fm) / (2.0 * h);
      }
      const double scale = 1.0 + fd.cwiseAbs().maxCoeff();
      EXPECT_LT((J_full - fd).cwiseAbs().maxCoeff(), 1e-6 * scale)
          << "phase " << ToString(c.phase) << " arm " << c.tracking_arm << " contact "
          << c.contact[0] << c.contact[1] << " continuous " << c.continuous;
      // The contact stiffness shows in d(v_t')/d(p_t) exactly when a force law is on.
      const dynamics::StateLayout L(s.model.robot);
      const int off = formulation == Formulation::kMomentum ? dynamics::kBaseDof : 0;
      const double stiffness_block =
          J.block(L.target_velocity - off, L.target_position - off, 2, 2).cwiseAbs().maxCoeff();
      if (c.contact[0] || c.contact[1]) {
        EXPECT_GT(stiffness_block, 0.5 * s.model.contact.stiffness / s.model.target.mass);
      } else {
        EXPECT_EQ(stiffness_block, 0.0);
      }
      // The kinematic pairs CVODE's linear solver eliminates: f_i = y_j exactly, so row i of
      // df/dy is e_j, in the differences too (the base's velocity is in y only in the full
      // formulation: 12 pairs there, 9 in the momentum formulation).
      const auto pairs = ode.KinematicPairs();
      EXPECT_EQ(pairs.size(), formulation == Formulation::kMomentum ? 9u : 12u);
      for (const auto& [i, j] : pairs) {
        ASSERT_LT(j, m);
        Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
        e(j) = 1.0;
        EXPECT_EQ(J_full.row(i), e) << "pair " << i << ", " << j;
        EXPECT_EQ(f0(i), y(j)) << "pair " << i << ", " << j;
        EXPECT_LT((fd.row(i) - e).cwiseAbs().maxCoeff(), 1e-9);
      }
      // Nothing depends on the quadratures (what lets CVODE integrate them apart): their
      // columns are zero, exactly, in the differences too.
      EXPECT_EQ(J_full.rightCols(n - m).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ(fd.rightCols(n - m).cwiseAbs().maxCoeff(), 0.0);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 24);
}

INSTANTIATE_TEST_SUITE_P(Formulations, CaptureOdeJacobian,
                         ::testing::Values(Formulation::kMomentum, Formulation::kFull));

// QuadratureRhs (what CVODE calls for the impulses, the dissipated energy and the actuator
// work) computes the same integrands as Rhs without the accelerations, and the step
// observer's EvaluateForPeaks at that point reuses them, under the same discrete state only.
class CaptureOdeQuadratures : public ::testing::TestWithParam<Formulation> {};

// Two capture ODEs of the paper's scene sharing one discrete state, `ode` to reuse its
// evaluations and `fresh` to compute afresh, at a random state with the given arms in contact
// (IMPACT, or APPROACH without contact).
struct TwoOdes {
  TwoOdes(Formulation formulation, ArmFlags contact, std::mt19937_64& rng)
      : s(PaperSimulationScenario()),
        x(RandomFullState(s, contact, rng)),
        controller(s.model.robot, s.model.target.radius, s.control, ApproachDirection(s)),
        discrete(s.model.robot.NumJoints()),
        ode(s, controller, formulation, discrete),
        fresh(s, controller, formulation, discrete) {
    discrete.force_active = contact;
    discrete.controller.in_contact = contact;
    discrete.controller.phase = contact[0] ? Phase::kImpact : Phase::kApproach;
    for (CaptureOde* o : {&ode, &fresh}) o->SetConservedMomentum(Eigen::Vector2d(0.3, -0.2), 0.1);
    ode.Compress(x, y);
  }
  Scenario s;
  Eigen::VectorXd x, y;  // the full state and the integrated one
  CaptureController controller;
  DiscreteState discrete;
  CaptureOde ode, fresh;
};

TEST_P(CaptureOdeQuadratures, QuadratureRhsIsTheTailOfRhsAndThePeaksReuseIt) {
  std::mt19937_64 rng(18);
  for (const ArmFlags contact :
       {ArmFlags{false, false}, ArmFlags{true, false}, ArmFlags{true, true}}) {
    TwoOdes two(GetParam(), contact, rng);
    DiscreteState& discrete = two.discrete;
    CaptureOde &ode = two.ode, &fresh = two.fresh;
    const Eigen::VectorXd& y = two.y;
    const int n = ode.Size(), q = ode.NumQuadratures();
    Eigen::VectorXd full(n), quad = Eigen::VectorXd::Constant(n, -99.0);
    ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(full)), 0);
    // The quadratures' own value does not matter: CVODE hands stale ones.
    Eigen::VectorXd stale = y;
    stale.tail(q).setConstant(123.0);
    ASSERT_EQ(ode.QuadratureRhs(0.0, AsSpan(stale), AsSpan(quad)), 0);
    for (int j = 0; j < q; ++j) {
      EXPECT_NEAR(quad(n - q + j), full(n - q + j), 1e-12 * (1.0 + std::abs(full(n - q + j))))
          << "quadrature " << j;
    }
    EXPECT_EQ(quad.head(n - q), Eigen::VectorXd::Constant(n - q, -99.0));  // left as it was
    if (contact[0]) {
      EXPECT_GT(quad(n - q + CaptureOde::kImpulse0), 0.0);  // a normal force
    }

    // The peaks at the same point: reused, and equal to a fresh evaluation.
    ode.EvaluateForPeaks(AsSpan(y));
    fresh.EvaluateForPeaks(AsSpan(y));
    EXPECT_EQ(ode.peak_reuses(), 1);
    EXPECT_EQ(fresh.peak_reuses(), 0);
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      EXPECT_EQ(ode.data().contact[k].force, fresh.data().contact[k].force);
    }
    EXPECT_EQ(ode.tau(), fresh.tau());
    // Another point, or another discrete state at the same point: computed afresh.
    Eigen::VectorXd moved = y;
    moved(0) += 1e-9;
    ode.EvaluateForPeaks(AsSpan(moved));
    EXPECT_EQ(ode.peak_reuses(), 1);
    discrete.controller.phase = Phase::kTrack;
    discrete.controller.tracking_arm = 0;
    ode.EvaluateForPeaks(AsSpan(y));
    EXPECT_EQ(ode.peak_reuses(), 1);
  }
}

// CVODE checks the event functions at each step's end, where it has just evaluated the
// quadratures: there they are read off that evaluation, and must be the numbers a fresh
// evaluation gives to the last bit, under whatever discrete state holds when they are asked.
TEST_P(CaptureOdeQuadratures, EventsAtTheQuadraturePointAreReadOffItToTheLastBit) {
  std::mt19937_64 rng(19);
  for (const ArmFlags contact :
       {ArmFlags{false, false}, ArmFlags{true, false}, ArmFlags{true, true}}) {
    TwoOdes two(GetParam(), contact, rng);
    DiscreteState& discrete = two.discrete;
    CaptureOde &ode = two.ode, &fresh = two.fresh;
    const Eigen::VectorXd& y = two.y;
    const int n = ode.Size(), q = ode.NumQuadratures();
    Eigen::VectorXd quad(n), stale = y;
    stale.tail(q).setConstant(123.0);
    ASSERT_EQ(ode.QuadratureRhs(0.0, AsSpan(stale), AsSpan(quad)), 0);

    std::array<double, kNumEvents> reused{}, expected{};
    // Under the discrete state of the quadratures' evaluation, then under others (both arms
    // touching arms the capture thresholds; tracking arms the target-speed event).
    for (int change = 0; change < 3; ++change) {
      if (change == 1) discrete.force_active = discrete.controller.in_contact = {true, true};
      if (change == 2) {
        discrete.controller.phase = Phase::kTrack;
        discrete.controller.tracking_arm = 1;
      }
      ode.Events(0.0, AsSpan(y), reused);
      fresh.Events(0.0, AsSpan(y), expected);
      EXPECT_EQ(ode.event_reuses(), change + 1);
      EXPECT_EQ(fresh.event_reuses(), 0);
      for (int i = 0; i < kNumEvents; ++i) {
        EXPECT_EQ(std::bit_cast<std::uint64_t>(reused[i]),
                  std::bit_cast<std::uint64_t>(expected[i]))
            << "event " << i << " after change " << change << ": " << reused[i] << " vs "
            << expected[i];
      }
    }
    // Another point: computed afresh.
    Eigen::VectorXd moved = y;
    moved(0) += 1e-9;
    ode.Events(0.0, AsSpan(moved), reused);
    EXPECT_EQ(ode.event_reuses(), 3);
  }
}

// An observation (samples, the singularity check, the controller's phases) needs what the
// state determines, not its accelerations: the same kinematics, H, forces and torques as a
// whole evaluation. After the step observer's peaks at the same point (an output point)
// nothing is computed again; after anything else wrote the workspace it is.
TEST_P(CaptureOdeQuadratures, ObservationIsTheWholeEvaluationsAndFollowsThePeaksAtTheSamePoint) {
  std::mt19937_64 rng(20);
  for (const ArmFlags contact : {ArmFlags{false, false}, ArmFlags{true, true}}) {
    TwoOdes two(GetParam(), contact, rng);
    DiscreteState& discrete = two.discrete;
    CaptureOde &ode = two.ode, &whole = two.fresh;
    const Eigen::VectorXd& y = two.y;
    Eigen::VectorXd x, xdot;
    ode.Expand(AsSpan(y), x);  // the full state y stands for (its base velocity from momentum)
    whole.Evaluate(x, xdot);

    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.observation_reuses(), 0);
    const auto& a = ode.data();
    const auto& b = whole.data();
    EXPECT_EQ(a.robot.mass_matrix, b.robot.mass_matrix);
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      EXPECT_EQ(a.robot.tip_position[k], b.robot.tip_position[k]);
      EXPECT_EQ(a.robot.tip_velocity[k], b.robot.tip_velocity[k]);
      EXPECT_EQ(a.contact[k].force, b.contact[k].force);
      EXPECT_EQ(a.contact[k].kin.penetration, b.contact[k].kin.penetration);
    }
    EXPECT_EQ(a.target_velocity, b.target_velocity);
    EXPECT_EQ(ode.tau(), whole.tau());

    // The peaks at an output point, then the observation there: computed once.
    Eigen::VectorXd ydot(ode.Size());
    ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(ydot)), 0);  // w_ now holds a trial point's
    ode.EvaluateForPeaks(AsSpan(y));
    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.observation_reuses(), 1);
    EXPECT_EQ(ode.data().robot.mass_matrix, b.robot.mass_matrix);
    EXPECT_EQ(ode.tau(), whole.tau());
    // A right-hand side in between, or another discrete state: computed again.
    ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(ydot)), 0);
    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.observation_reuses(), 1);
    discrete.controller.phase = Phase::kTrack;
    discrete.controller.tracking_arm = 0;
    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.observation_reuses(), 1);
    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.observation_reuses(), 2);
  }
}

// A run expands its current point once (Run::State, ExpandPoint) and observes it from that
// expansion: the full state, the kinematics, H, forces and torques are a fresh evaluation's
// to the last bit, and the quadratures are the point's even where the step observer's peaks
// (which do not read them) evaluated the same point first.
TEST_P(CaptureOdeQuadratures, AnObservationStartsFromThePointsExpansionWithTheSameNumbers) {
  std::mt19937_64 rng(21);
  for (const ArmFlags contact : {ArmFlags{false, false}, ArmFlags{true, true}}) {
    TwoOdes two(GetParam(), contact, rng);
    CaptureOde &ode = two.ode, &fresh = two.fresh;
    const int q = ode.NumQuadratures();
    Eigen::VectorXd y = two.y;
    for (int j = 0; j < q; ++j) y(y.size() - q + j) = 0.1 * (j + 1);  // the quadratures so far
    Eigen::VectorXd x_fresh;
    fresh.Expand(AsSpan(y), x_fresh);
    fresh.EvaluateObservation(AsSpan(y));

    EXPECT_EQ(ode.ExpandPoint(AsSpan(y)), x_fresh);
    EXPECT_EQ(ode.expansion_reuses(), 0);
    ode.EvaluateObservation(AsSpan(y));
    EXPECT_EQ(ode.expansion_reuses(), 1);
    const auto& a = ode.data();
    const auto& b = fresh.data();
    EXPECT_EQ(a.robot.mass_matrix, b.robot.mass_matrix);
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      EXPECT_EQ(a.robot.tip_velocity[k], b.robot.tip_velocity[k]);
      EXPECT_EQ(a.contact[k].force, b.contact[k].force);
    }
    EXPECT_EQ(ode.tau(), fresh.tau());

    // A right-hand side in between writes the workspace: expanded again.
    Eigen::VectorXd ydot(ode.Size());
    ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(ydot)), 0);
    EXPECT_EQ(ode.ExpandPoint(AsSpan(y)), x_fresh);
    EXPECT_EQ(ode.expansion_reuses(), 1);
    // The peaks at the point with its quadratures unread (zero), then the point itself: its
    // expansion is taken over, with y's quadratures.
    ASSERT_EQ(ode.Rhs(0.0, AsSpan(y), AsSpan(ydot)), 0);
    Eigen::VectorXd unread = y;
    unread.tail(q).setZero();
    ode.EvaluateForPeaks(AsSpan(unread));
    EXPECT_EQ(ode.ExpandPoint(AsSpan(y)), x_fresh);
    EXPECT_EQ(ode.expansion_reuses(), 2);
    EXPECT_NE(x_fresh.tail(q), Eigen::VectorXd::Zero(q));  // the check above can fail
  }
}

INSTANTIATE_TEST_SUITE_P(Formulations, CaptureOdeQuadratures,
                         ::testing::Values(Formulation::kMomentum, Formulation::kFull));

// The exact Jacobian changes only how CVODE's Newton iteration converges: the run gives the
// same outcome and t_c to well within the accuracy condition, with 33 fewer right-hand sides
// per Jacobian.
// A capture run keeps CVODE's exact Jacobian up to 200 steps (EffectiveIntegratorOptions):
// fewer Jacobians than CVODE's 51-step default, and the same capture to well within the
// accuracy condition.
TEST(CaptureOdeJacobian, KeptLongerTheRunCapturesAtTheSameTimeWithFewerJacobians) {
  const Scenario kept = PaperSimulationScenario();
  Scenario cvode_default = kept;
  cvode_default.integrator.max_steps_between_jacobians = 51;
  const RunResult a = Simulate(kept, SimulationOptions{});
  const RunResult b = Simulate(cvode_default, SimulationOptions{});
  ASSERT_EQ(a.outcome, Outcome::kCaptured);
  ASSERT_EQ(b.outcome, Outcome::kCaptured);
  EXPECT_NEAR(a.capture_time, b.capture_time, 1e-4);
  EXPECT_EQ(a.impacts, b.impacts);
  EXPECT_LT(a.stats.jacobian_evaluations, 0.6 * b.stats.jacobian_evaluations);
}

TEST(CaptureOdeJacobian, PaperSimulationAgreesWithDifferenceQuotients) {
  Scenario s = PaperSimulationScenario();
  SimulationOptions o;
  o.record_samples = false;
  const RunResult exact = Simulate(s, o);
  s.integrator.system_jacobian = false;
  const RunResult dq = Simulate(s, o);
  ASSERT_EQ(exact.outcome, Outcome::kCaptured);
  ASSERT_EQ(dq.outcome, Outcome::kCaptured);
  EXPECT_NEAR(exact.capture_time, dq.capture_time, 1e-4);
  EXPECT_EQ(exact.impacts, dq.impacts);
  EXPECT_LT(exact.stats.rhs_evaluations,
            dq.stats.rhs_evaluations - 20 * dq.stats.jacobian_evaluations);
}

}  // namespace
}  // namespace recap::planner::internal
