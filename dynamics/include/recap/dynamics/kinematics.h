// Kinematics of the planar free-floating chaser (MODEL.md Section 2), written once
// for any scalar type (double, ceres::Jet) so that estimation can differentiate it.
//
// Usage:
//   RobotData<double> data(robot);        // allocated once; everything below is in place
//   ForwardKinematics(robot, q, qd, data); // positions, angles, velocities, bias accelerations
//   PointJacobian(robot, data, {arm, link}, point, J);   // J: 2 x Dof, v_point = J qd
//
// Conventions: link j of arm k has absolute angle psi_kj = theta0 + pi/2 + sum_{i<=j} phi_ki,
// joint positions p_k1 = r0 + R(theta0) b_k, p_k(j+1) = p_kj + L_j e(psi_kj); the tip centre
// is the distal end of the last link. Velocities of a point r fixed to link j:
//   v = v0 + theta0_dot z x (r - r0) + sum_{i<=j} phi_ki_dot z x (r - p_ki),
// so every column of a point Jacobian is z x (lever arm). The "bias" acceleration of a
// point (its acceleration when qdd = 0, i.e. Jdot qd) is -sum of Omega^2 times each
// segment on the way, since in the plane d^2/dt^2 e(psi) = -psi_dot^2 e(psi) + psi_ddot e_perp.
//
// Nothing here allocates after RobotData's construction: all matrices have a fixed
// maximum size (kMaxDof).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <type_traits>

#include "recap/dynamics/model.h"

namespace recap::dynamics {

template <typename S>
using Vec2 = Eigen::Matrix<S, 2, 1>;
template <typename S>
using VecN = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
template <typename S>
using MatN = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;
template <typename S>
using Mat2N = Eigen::Matrix<S, 2, Eigen::Dynamic, 0, 2, kMaxDof>;
template <typename S>
using Mat6N = Eigen::Matrix<S, 2 * 3, Eigen::Dynamic, 0, 2 * 3, kMaxDof>;

// 2-D cross product (z component) and z x r.
template <typename S>
inline S Cross(const Vec2<S>& a, const Vec2<S>& b) {
  return a.x() * b.y() - a.y() * b.x();
}
template <typename S>
inline Vec2<S> Perp(const Vec2<S>& r) {
  return Vec2<S>(-r.y(), r.x());
}
template <typename S>
inline Vec2<S> UnitVector(const S& angle) {
  using std::cos;
  using std::sin;
  return Vec2<S>(cos(angle), sin(angle));
}

// f(std::integral_constant<int, N>) with N = n for arms of 1 to 4 links, N = 0 otherwise:
// the kinematics and H loop over an arm's links with the count known at compile time where
// it can be, so that GCC unrolls them (it keeps loops over a run-time count), and over n
// otherwise; both run the same operations in the same order, so they give the same bits.
template <typename F>
void WithArmLength(int n, F&& f) {
  switch (n) {
    case 1: f(std::integral_constant<int, 1>{}); break;
    case 2: f(std::integral_constant<int, 2>{}); break;
    case 3: f(std::integral_constant<int, 3>{}); break;
    case 4: f(std::integral_constant<int, 4>{}); break;
    default: f(std::integral_constant<int, 0>{}); break;
  }
}

// A body of the chaser: the base (arm = -1) or link `link` (0-based) of arm `arm`.
struct BodyId {
  int arm = -1;
  int link = 0;
  bool IsBase() const { return arm < 0; }
};

template <typename S>
struct RobotData {
  using LinkArray2 = std::array<Vec2<S>, kMaxLinksPerArm + 1>;
  using LinkArray = std::array<S, kMaxLinksPerArm>;

  explicit RobotData(const Robot& robot) { Resize(robot); }
  void Resize(const Robot& robot) {
    const int n = robot.Dof();
    q.setZero(n);
    qd.setZero(n);
    mass_matrix.setZero(n, n);
    bias.setZero(n);
  }

  VecN<S> q, qd;
  Vec2<S> base_position, base_velocity;
  S base_angle, base_rate;
  // Per arm: joint positions p_k1.. and the tip centre as the last entry; the velocity and
  // bias acceleration of each joint point; absolute link angles psi and rates Omega;
  // centre of mass positions and velocities.
  std::array<LinkArray2, kNumArms> joint_position, joint_velocity, joint_bias;
  std::array<LinkArray, kNumArms> link_angle, link_rate;
  std::array<LinkArray2, kNumArms> com_position, com_velocity;
  std::array<Vec2<S>, kNumArms> tip_position, tip_velocity;
  // The unit vectors along the links (cos psi, sin psi) and the base-to-mount vectors, kept
  // for UpdateVelocities.
  std::array<LinkArray2, kNumArms> link_direction;
  std::array<Vec2<S>, kNumArms> mount_lever;
  // Filled by ComputeMassMatrix (dynamics.h): H(q) and c(q, qd).
  MatN<S> mass_matrix;
  VecN<S> bias;
};

// The velocities (and bias accelerations) of ForwardKinematics for the positions already in
// d (ForwardKinematics at the same q, any qd): the same numbers, without the trigonometry.
template <typename S, typename DerivedQd>
void UpdateVelocities(const Robot& robot, const Eigen::MatrixBase<DerivedQd>& qd, RobotData<S>& d) {
  d.qd = qd;
  d.base_velocity = Vec2<S>(d.qd(0), d.qd(1));
  d.base_rate = d.qd(2);
  for (int k = 0; k < kNumArms; ++k) {
    const Arm& arm = robot.arms[k];
    const int offset = robot.JointOffset(k);
    const Vec2<S>& lever = d.mount_lever[k];
    Vec2<S> v = d.base_velocity + d.base_rate * Perp(lever);
    Vec2<S> a = -(d.base_rate * d.base_rate) * lever;
    S omega = d.base_rate;
    const int n = robot.NumLinks(k);
    WithArmLength(n, [&](auto length) {
      const int links = length() > 0 ? length() : n;
#pragma GCC unroll 8
      for (int j = 0; j < links; ++j) {
        const Link& link = arm.links[j];
        omega += d.qd(offset + j);
        d.joint_velocity[k][j] = v;
        d.joint_bias[k][j] = a;
        d.link_rate[k][j] = omega;
        const Vec2<S>& e = d.link_direction[k][j];
        const Vec2<S> e_perp = Perp(e);
        d.com_velocity[k][j] = v + (omega * S(link.com)) * e_perp;
        v += (omega * S(link.length)) * e_perp;
        a -= (omega * omega * S(link.length)) * e;
      }
    });
    d.joint_velocity[k][n] = v;
    d.joint_bias[k][n] = a;
    d.tip_velocity[k] = v;
  }
}

// ForwardKinematics' positions alone (joints, centres of mass, tips, link angles and
// directions): its velocities then come from UpdateVelocities, the same numbers as
// ForwardKinematics gives.
template <typename S, typename DerivedQ>
void ForwardPositions(const Robot& robot, const Eigen::MatrixBase<DerivedQ>& q, RobotData<S>& d) {
  using std::cos;
  using std::sin;
  d.q = q;
  d.base_position = Vec2<S>(d.q(0), d.q(1));
  d.base_angle = d.q(2);
  const S c0 = cos(d.base_angle), s0 = sin(d.base_angle);
  for (int k = 0; k < kNumArms; ++k) {
    const Arm& arm = robot.arms[k];
    const int offset = robot.JointOffset(k);
    const Vec2<S> mount(S(arm.mount.x()), S(arm.mount.y()));
    const Vec2<S> lever(c0 * mount.x() - s0 * mount.y(), s0 * mount.x() + c0 * mount.y());
    d.mount_lever[k] = lever;
    Vec2<S> p = d.base_position + lever;
    S psi = d.base_angle + S(M_PI / 2);
    const int n = robot.NumLinks(k);
    WithArmLength(n, [&](auto length) {
      const int links = length() > 0 ? length() : n;
#pragma GCC unroll 8
      for (int j = 0; j < links; ++j) {
        const Link& link = arm.links[j];
        psi += d.q(offset + j);
        d.joint_position[k][j] = p;
        d.link_angle[k][j] = psi;
        const Vec2<S> e = UnitVector(psi);
        d.link_direction[k][j] = e;
        d.com_position[k][j] = p + S(link.com) * e;
        p += S(link.length) * e;
      }
    });
    d.joint_position[k][n] = p;
    d.tip_position[k] = p;
  }
}

template <typename S, typename DerivedQ, typename DerivedQd>
void ForwardKinematics(const Robot& robot, const Eigen::MatrixBase<DerivedQ>& q,
                       const Eigen::MatrixBase<DerivedQd>& qd, RobotData<S>& d) {
  ForwardPositions(robot, q, d);
  UpdateVelocities(robot, qd, d);
}

// Velocity of the point `point` (inertial coordinates) moving with `body`.
template <typename S>
Vec2<S> PointVelocity(const RobotData<S>& d, BodyId body, const Vec2<S>& point) {
  if (body.IsBase()) return d.base_velocity + d.base_rate * Perp(Vec2<S>(point - d.base_position));
  const Vec2<S> r = point - d.joint_position[body.arm][body.link];
  return d.joint_velocity[body.arm][body.link] + d.link_rate[body.arm][body.link] * Perp(r);
}

// Jdot qd of that point: its acceleration when qdd = 0.
template <typename S>
Vec2<S> PointBiasAcceleration(const RobotData<S>& d, BodyId body, const Vec2<S>& point) {
  if (body.IsBase()) {
    return -(d.base_rate * d.base_rate) * Vec2<S>(point - d.base_position);
  }
  const S& omega = d.link_rate[body.arm][body.link];
  const Vec2<S> r = point - d.joint_position[body.arm][body.link];
  return d.joint_bias[body.arm][body.link] - (omega * omega) * r;
}

// J (2 x Dof) with v_point = J qd for a point fixed to `body`.
template <typename S, typename Derived>
void PointJacobian(const Robot& robot, const RobotData<S>& d, BodyId body, const Vec2<S>& point,
                   Eigen::MatrixBase<Derived> const& J_out) {
  auto& J = const_cast<Eigen::MatrixBase<Derived>&>(J_out);
  J.setZero();
  J(0, 0) = S(1);
  J(1, 1) = S(1);
  J.col(2) = Perp(Vec2<S>(point - d.base_position));
  if (body.IsBase()) return;
  const int offset = robot.JointOffset(body.arm);
  for (int i = 0; i <= body.link; ++i) {
    J.col(offset + i) = Perp(Vec2<S>(point - d.joint_position[body.arm][i]));
  }
}

// J_omega (1 x Dof, as a row written into a vector of length Dof) with
// omega_body = J_omega qd: ones at theta0 and at each joint up to the body's.
template <typename S, typename Derived>
void AngularJacobian(const Robot& robot, BodyId body, Eigen::MatrixBase<Derived> const& J_out) {
  auto& J = const_cast<Eigen::MatrixBase<Derived>&>(J_out);
  J.setZero();
  J(2) = S(1);
  if (body.IsBase()) return;
  const int offset = robot.JointOffset(body.arm);
  for (int i = 0; i <= body.link; ++i) J(offset + i) = S(1);
}

inline BodyId LastLink(const Robot& robot, int arm) { return {arm, robot.NumLinks(arm) - 1}; }

}  // namespace recap::dynamics
