// The same physics runs on ceres::Jet: values equal the double ones, and derivatives
// with respect to the target and contact parameters equal finite differences.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "recap/dynamics/contact.h"
#include "recap/dynamics/system.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

using Jet = ceres::Jet<double, 3>;

// Friction force on the target as a function of (K, C, mu) at a fixed contact state.
template <typename S>
Vec2<S> Force(const S& K, const S& C, const S& mu) {
  ContactParams<S> p;
  p.stiffness = K;
  p.damping = C;
  p.friction = mu;
  p.regularization = S(1e-4);
  const auto f = ComputeContactForce<S>(p, S(0.35), S(0.1), Vec2<S>(S(0.449), S(0.01)),
                                        Vec2<S>(S(-0.02), S(0.01)), S(0.17), Vec2<S>::Zero(),
                                        Vec2<S>(S(0.001), S(0.0)), S(0.0), true);
  return f.force;
}

TEST(JetPhysics, ContactForceDerivativesMatchFiniteDifferences) {
  const Jet K(900.0, 0), C(6.0, 1), mu(0.1, 2);
  const Vec2<Jet> f = Force(K, C, mu);
  const Eigen::Vector2d f0 = Force(900.0, 6.0, 0.1);
  EXPECT_NEAR(f.x().a, f0.x(), 1e-14);
  const double h = 1e-6;
  const Eigen::Vector2d dK = (Force(900.0 + h, 6.0, 0.1) - Force(900.0 - h, 6.0, 0.1)) / (2 * h);
  const Eigen::Vector2d dC = (Force(900.0, 6.0 + h, 0.1) - Force(900.0, 6.0 - h, 0.1)) / (2 * h);
  const Eigen::Vector2d dmu = (Force(900.0, 6.0, 0.1 + h) - Force(900.0, 6.0, 0.1 - h)) / (2 * h);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(f(i).v(0), dK(i), 1e-7);
    EXPECT_NEAR(f(i).v(1), dC(i), 1e-7);
    EXPECT_NEAR(f(i).v(2), dmu(i), 1e-7);
  }
}

TEST(JetPhysics, RobotKinematicsAndMassMatrixRunOnJets) {
  std::mt19937_64 rng(2);
  const Robot r = PaperSimulationModel().robot;
  const Eigen::VectorXd q = testing::RandomVector(r.Dof(), 1.0, rng);
  const Eigen::VectorXd qd = testing::RandomVector(r.Dof(), 1.0, rng);
  RobotData<double> d(r);
  ForwardKinematics(r, q, qd, d);
  ComputeMassMatrix(r, d);
  using J1 = ceres::Jet<double, 1>;
  VecN<J1> qj(r.Dof()), qdj(r.Dof());
  for (int i = 0; i < r.Dof(); ++i) {
    qj(i) = J1(q(i));  // constants, except phi_11 below
    qdj(i) = J1(qd(i));
  }
  qj(3).v(0) = 1.0;  // d/d phi_11
  RobotData<J1> dj(r);
  ForwardKinematics(r, qj, qdj, dj);
  ComputeMassMatrix(r, dj);
  EXPECT_NEAR(dj.mass_matrix(4, 5).a, d.mass_matrix(4, 5), 1e-12);
  // d tip_x / d phi_11 is the Jacobian entry.
  Mat2N<double> J(2, r.Dof());
  PointJacobian(r, d, LastLink(r, 0), d.tip_position[0], J);
  EXPECT_NEAR(dj.tip_position[0].x().v(0), J(0, 3), 1e-12);
}

}  // namespace
}  // namespace recap::dynamics
