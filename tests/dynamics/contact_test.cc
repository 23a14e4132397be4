// The contact law of MODEL.md 4 and the conservation laws of the whole system.
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "recap/dynamics/system.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using testing::RandomStateInContact;
using testing::RandomVector;

ContactForce<double> Evaluate(const Contact& params, double gap, const Eigen::Vector2d& v_rel,
                              bool active) {
  // Tip at the origin, target on +x at distance r_t + r_e + gap.
  const double r_t = 0.35, r_e = 0.1;
  return ComputeContactForce<double>(params, r_t, r_e, Eigen::Vector2d(r_t + r_e + gap, 0.0),
                                     v_rel, 0.0, Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                     0.0, active);
}

TEST(Contact, NoForceWithoutContact) {
  const Contact p = PaperSimulationModel().contact;
  const auto f = Evaluate(p, -0.01, Eigen::Vector2d(-0.1, 0.2), /*active=*/false);
  EXPECT_EQ(f.force.norm(), 0.0);
  EXPECT_NEAR(f.kin.penetration, 0.01, 1e-15);  // the geometry is still reported
  const auto g = Evaluate(p, 0.01, Eigen::Vector2d(-0.1, 0.2), /*active=*/false);
  EXPECT_EQ(g.force.norm(), 0.0);
}

TEST(Contact, NormalForceIsNeverAdhesive) {
  for (NormalLaw law : {NormalLaw::kSpringDamper, NormalLaw::kHuntCrossley}) {
    Contact p = PaperSimulationModel().contact;
    p.law = law;
    p.hc_damping = 5.0;
    std::mt19937_64 rng(5);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2d v = RandomVector(2, 1.0, rng);
      const double delta = 0.01 * RandomVector(1, 1.0, rng)(0);
      const auto f = Evaluate(p, -delta, v, true);
      EXPECT_GE(f.normal_force, 0.0);
      // The normal component of the force on the target pushes it away from the tip (+x).
      EXPECT_GE(f.force.dot(f.kin.normal), 0.0);
    }
  }
}

TEST(Contact, SpringDamperLawMatchesEquation6) {
  const Contact p = PaperSimulationModel().contact;
  // Target moving towards the tip (-x) at 0.02 m/s with 1 mm penetration.
  const auto f = Evaluate(p, -1e-3, Eigen::Vector2d(-0.02, 0.0), true);
  EXPECT_NEAR(f.kin.penetration, 1e-3, 1e-15);
  EXPECT_NEAR(f.kin.penetration_rate, 0.02, 1e-15);
  EXPECT_NEAR(f.normal_force, 900 * 1e-3 + 6 * 0.02, 1e-12);
  // Separating fast: the damper would pull; the clamp gives zero.
  const auto g = Evaluate(p, -1e-3, Eigen::Vector2d(0.5, 0.0), true);
  EXPECT_EQ(g.normal_force, 0.0);
}

TEST(Contact, FrictionOpposesSlipAndIsBoundedByCoulomb) {
  const Contact p = PaperSimulationModel().contact;
  for (double vy : {-0.3, -1e-3, 1e-5, 2e-2, 0.4}) {
    const auto f = Evaluate(p, -2e-3, Eigen::Vector2d(0.0, vy), true);
    // The target slides along t; the friction on it opposes that sliding.
    EXPECT_LT(f.friction_force * f.kin.slip_velocity, 0.0) << vy;
    EXPECT_LE(std::abs(f.friction_force), p.friction * f.normal_force + 1e-15);
  }
  // Far above the regularisation speed it is Coulomb's mu f_n.
  const auto f = Evaluate(p, -2e-3, Eigen::Vector2d(0.0, 0.1), true);
  EXPECT_NEAR(std::abs(f.friction_force), p.friction * f.normal_force, 1e-6 * f.normal_force);
}

TEST(Contact, SpinOfTheTargetIsSlipAtTheContactPoint) {
  const Contact p = PaperSimulationModel().contact;
  const double r_t = 0.35, r_e = 0.1, w = 0.2;
  // Tip at the origin, target on +x, spinning counter-clockwise: its point P moves -y, i.e.
  // along -t (t = z x n = +y for n = +x): slip is -w r_t.
  const auto f = ComputeContactForce<double>(p, r_t, r_e, Eigen::Vector2d(r_t + r_e - 1e-3, 0),
                                             Eigen::Vector2d::Zero(), w, Eigen::Vector2d::Zero(),
                                             Eigen::Vector2d::Zero(), 0.0, true);
  EXPECT_NEAR(f.kin.slip_velocity, -w * r_t, 1e-15);
  EXPECT_NEAR(f.kin.point.x(), r_e - 1e-3, 1e-15);
  // Friction's torque on the target opposes its spin.
  EXPECT_LT(f.target_torque * w, 0.0);
}

// The paper's model under one normal law (Hunt-Crossley stiff enough to hold the tips) in a
// random state with both arms in contact, evaluated, with random joint torques and the state
// derivative they give.
struct InContact {
  Model m;
  Eigen::VectorXd x;
  SystemData<double> data;
  Eigen::VectorXd tau, xdot;
};

InContact RandomlyInContact(NormalLaw law, std::mt19937_64& rng) {
  Model m = PaperSimulationModel();
  m.contact.law = law;
  m.contact.stiffness = law == NormalLaw::kHuntCrossley ? 1e6 : 900.0;
  m.contact.hc_damping = 2.0;
  Eigen::VectorXd x = RandomStateInContact(m, rng, 5e-3);  // sets the target's radius
  InContact c{m, std::move(x), SystemData<double>(m.robot), {}, {}};
  EvaluateSystem(c.m, {true, true}, c.x, c.data);
  c.tau = RandomVector(m.robot.NumJoints(), 20.0, rng);
  c.xdot.resize(c.x.size());
  ComputeStateDerivative(c.m, c.tau, Eigen::VectorXd::Zero(6), c.data, c.xdot);
  return c;
}

// The balance (momenta, energies) of m in state s, both arms in contact.
SystemBalance<double> BalanceAt(const Model& m, const Eigen::VectorXd& s) {
  SystemData<double> data(m.robot);
  EvaluateSystem(m, {true, true}, s, data);
  return ComputeBalance(m, data);
}

// d/dt f(x(t)) along xdot by a central difference of step h (evaluated: an Eigen expression
// would outlive the two values it reads).
template <typename F>
auto RateAlong(F f, const Eigen::VectorXd& x, const Eigen::VectorXd& xdot, double h)
    -> decltype(f(x)) {
  return (f(x + h * xdot) - f(x - h * xdot)) / (2 * h);
}

class ConservationTest : public ::testing::TestWithParam<NormalLaw> {};

TEST_P(ConservationTest, MomentumRatesVanishInContact) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const InContact c = RandomlyInContact(GetParam(), rng);
    ASSERT_GT(c.data.contact[0].normal_force + c.data.contact[1].normal_force, 0.0);
    // Momenta are linear in velocities at fixed positions; d/dt = dP/dx . xdot. Use a tiny
    // step along xdot and compare the momentum before and after (central difference).
    auto momenta = [&](const Eigen::VectorXd& s) {
      const SystemBalance<double> b = BalanceAt(c.m, s);
      return Eigen::Vector3d(b.linear_momentum.x(), b.linear_momentum.y(), b.angular_momentum);
    };
    const Eigen::Vector3d rate = RateAlong(momenta, c.x, c.xdot, 1e-7);
    const double scale = c.data.contact[0].force.norm() + c.data.contact[1].force.norm();
    EXPECT_LT(rate.head<2>().norm(), 1e-6 * scale) << rate.transpose();
    EXPECT_LT(std::abs(rate(2)), 1e-6 * scale) << rate.transpose();
  }
}

TEST_P(ConservationTest, PowerBalanceHolds) {
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 20; ++trial) {
    const InContact c = RandomlyInContact(GetParam(), rng);
    const SystemBalance<double> b = ComputeBalance(c.m, c.data);
    const double actuator = ActuatorPower(c.m.robot, c.data.robot, c.tau);
    auto energy = [&](const Eigen::VectorXd& s) {
      const SystemBalance<double> bb = BalanceAt(c.m, s);
      return bb.kinetic_energy + bb.contact_potential;
    };
    const double dEdt = RateAlong(energy, c.x, c.xdot, 1e-6);
    const double expected = actuator - b.contact_dissipation;
    EXPECT_NEAR(dEdt, expected, 1e-6 * (std::abs(actuator) + b.contact_dissipation + 1.0));
    EXPECT_GE(b.contact_dissipation, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(BothNormalLaws, ConservationTest,
                         ::testing::Values(NormalLaw::kSpringDamper, NormalLaw::kHuntCrossley));

}  // namespace
}  // namespace recap::dynamics
