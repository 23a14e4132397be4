// Robots and states for the dynamics tests: the paper's robot and random ones.
#pragma once

#include <random>

#include "recap/dynamics/model.h"
#include "recap/dynamics/paper_model.h"
#include "recap/dynamics/system.h"

namespace recap::dynamics::testing {

// A robot with `n0` and `n1` links per arm and random (but physical) parameters.
inline Robot RandomRobot(int n0, int n1, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.2, 1.0);
  Robot r;
  r.base = Base{50.0 + 100.0 * u(rng), 5.0 + 20.0 * u(rng), Eigen::Vector2d(1.0, 1.0)};
  for (int k = 0; k < kNumArms; ++k) {
    const int n = k == 0 ? n0 : n1;
    r.arms[k].mount = Eigen::Vector2d((k == 0 ? -1 : 1) * 0.5 * u(rng), 0.5 * u(rng));
    r.arms[k].tip_radius = 0.05 + 0.1 * u(rng);
    for (int j = 0; j < n; ++j) {
      const double length = 0.2 + 0.5 * u(rng);
      const double mass = 5.0 + 20.0 * u(rng);
      r.arms[k].links.push_back(
          Link{length, length * u(rng), mass, mass * length * length / 12 * u(rng)});
    }
  }
  return r;
}

inline Eigen::VectorXd RandomVector(int n, double scale, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = scale * u(rng);
  return v;
}

// A state of `model` in which both tips penetrate the target by about `depth`
// (the target is placed between the tips by moving it, and the tips' geometry is
// adjusted by choosing the target radius on the model). Returns the full state.
inline Eigen::VectorXd RandomStateInContact(Model& model, std::mt19937_64& rng, double depth) {
  const Robot& robot = model.robot;
  const StateLayout L(robot);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(L.size);
  RobotData<double> d(robot);
  const double r_e = std::max(robot.arms[0].tip_radius, robot.arms[1].tip_radius);
  do {  // until the tips are far enough apart for a target of radius >= 0.1 m between them
    x.segment(L.q, L.dof) = RandomVector(L.dof, 0.8, rng);
    x.segment(L.qd, L.dof) = RandomVector(L.dof, 0.5, rng);
    ForwardKinematics(robot, x.segment(L.q, L.dof), x.segment(L.qd, L.dof), d);
  } while (0.5 * (d.tip_position[0] - d.tip_position[1]).norm() < r_e + 0.1);
  // Target centre at the tips' midpoint; radius so that both tips penetrate by `depth`
  // (using the larger tip distance, the nearer tip penetrates more).
  const Eigen::Vector2d mid = 0.5 * (d.tip_position[0] + d.tip_position[1]);
  const double half = 0.5 * (d.tip_position[0] - d.tip_position[1]).norm();
  model.target.radius = half - r_e + depth;
  x.segment<2>(L.target_position) = mid + Eigen::Vector2d(0.0, 1e-3);
  x(L.target_angle) = 0.3;
  x.segment<2>(L.target_velocity) = RandomVector(2, 0.3, rng);
  x(L.target_rate) = 0.7;
  x.segment(L.phi_ref, L.joints) = x.segment(L.q + 3, L.joints);
  return x;
}

}  // namespace recap::dynamics::testing
