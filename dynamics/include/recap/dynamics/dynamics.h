// Joint-space dynamics of the chaser (MODEL.md Section 3) and the generalised
// Jacobian of its two tips (Section 5.4), for any scalar type.
//
//   H(q) qdd + c(q, qd) = Q,   H = sum_b m_b Jv_b^T Jv_b + I_b Jw_b^T Jw_b,
//                              c = sum_b m_b Jv_b^T (Jv_b_dot qd)
//
// Call ForwardKinematics first; ComputeMassMatrix fills data.mass_matrix and data.bias.
// Each link's Jacobian has non-zero columns only for x0, y0, theta0 and the joints up to
// its own, so H is accumulated over those columns alone (no 2 x Dof products of zeros).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/Core>

#include "recap/dynamics/kinematics.h"

namespace recap::dynamics {

// c(q, qd) alone, when H is already known at these positions.
template <typename S>
void ComputeVelocityTerm(const Robot& robot, RobotData<S>& d);

namespace internal {

// Arm k's share of H (see ComputeMassMatrix). N > 0 is its number of links known at compile
// time (WithArmLength), so that the loops unroll (GCC keeps the outer ones without the
// pragmas: 556 instead of 380 instructions at 3 links) and the branches on u fold; N = 0
// takes it at run time. Both give the same bits.
template <int N, typename S>
void AddArmMass(const Arm& arm, const RobotData<S>& d, int k, int offset, int n_run,
                S* H, Eigen::Index ld) {
  const int n = N > 0 ? N : n_run;
  constexpr int kRotations = (N > 0 ? N : kMaxLinksPerArm) + 1;
  const Link* links = arm.links.data();
  std::array<int, kRotations> col;
  std::array<Vec2<S>, kRotations> pivot, first_moment;
  // {}: GCC cannot see through the unrolled general loops that n < kRotations.
  std::array<S, kRotations> inertia_about{};
  col[0] = 2;
  pivot[0] = d.base_position;
  for (int i = 0; i < n; ++i) {
    col[i + 1] = offset + i;
    pivot[i + 1] = d.joint_position[k][i];
  }
  S arm_mass(0);
#pragma GCC unroll 8
  for (int u = 0; u <= n; ++u) {
    Vec2<S> moment = Vec2<S>::Zero();
    S inertia(0);
#pragma GCC unroll 8
    for (int l = u == 0 ? 0 : u - 1; l < n; ++l) {
      const S m(links[l].mass);
      const Vec2<S> r = d.com_position[k][l] - pivot[u];
      if (u == 0) arm_mass += m;
      moment += m * r;
      inertia += S(links[l].inertia) + m * r.squaredNorm();
    }
    first_moment[u] = moment;
    inertia_about[u] = inertia;
  }
  // H(i, col[w]) is column[w][i].
  std::array<S*, kRotations> column;
  for (int w = 0; w <= n; ++w) column[w] = H + col[w] * ld;
  S* const column_x = H;
  S* const column_y = H + ld;
  column_x[0] += arm_mass;
  column_y[1] += arm_mass;
#pragma GCC unroll 8
  for (int w = 0; w <= n; ++w) {
    const Vec2<S> translation = Perp(first_moment[w]);
    column[w][0] += translation.x();
    column[w][1] += translation.y();
    column_x[col[w]] += translation.x();
    column_y[col[w]] += translation.y();
#pragma GCC unroll 8
    for (int u = 0; u <= w; ++u) {
      const S h = inertia_about[w] + Vec2<S>(pivot[w] - pivot[u]).dot(first_moment[w]);
      column[w][col[u]] += h;
      if (u != w) column[u][col[w]] += h;  // col is strictly increasing
    }
  }
}

}  // namespace internal

// H(q) and, unless with_bias is false, c(q, qd) (else c = 0). H needs only the positions.
//
// From composite bodies rather than link by link. Arm k's rotational coordinates u are
// theta0 (pivot p_u: the base's centre, moving every link of the arm) and joint i (pivot:
// joint i, moving links i...). With the composites of the links u moves,
//   M_u = sum m_l,   D_u = sum m_l (r_l - p_u),   J_u = sum I_l + m_l |r_l - p_u|^2
// (mass, first moment and inertia about p_u), and u shallower than w (u moves what w moves):
//   H(u, w) += J_w + (p_w - p_u) . D_w,   H(x|y, w) += (z x D_w)_x|y,   H(x, x) += M_theta0,
// since the velocity of r_l due to u is z x (r_l - p_u) and (z x a) . (z x b) = a . b.
// Arms of 1 to 4 links take a kernel compiled for their length (the loops unrolled: 1.4 k ->
// 0.86 k instructions a call at 3 links), longer ones the general loops; the bits are the same.
template <typename S>
void ComputeMassMatrix(const Robot& robot, RobotData<S>& d, bool with_bias = true) {
  auto& H = d.mass_matrix;
  H.setZero();
  const S m0(robot.base.mass);
  H(0, 0) = m0;
  H(1, 1) = m0;
  H(2, 2) = S(robot.base.inertia);
  S* h = H.data();
  const Eigen::Index ld = H.rows();
  for (int k = 0; k < kNumArms; ++k) {
    const Arm& arm = robot.arms[k];
    const int offset = robot.JointOffset(k);
    const int n = robot.NumLinks(k);
    WithArmLength(n, [&](auto length) {
      internal::AddArmMass<decltype(length)::value>(arm, d, k, offset, n, h, ld);
    });
  }
  if (with_bias) {
    ComputeVelocityTerm(robot, d);
  } else {
    d.bias.setZero();
  }
}

// c(q, qd) alone (needs ForwardKinematics with velocities).
template <typename S>
void ComputeVelocityTerm(const Robot& robot, RobotData<S>& d) {
  auto& c = d.bias;
  c.setZero();
  for (int k = 0; k < kNumArms; ++k) {
    const int offset = robot.JointOffset(k);
    const int n = robot.NumLinks(k);
    WithArmLength(n, [&](auto length) {
      const int links = length() > 0 ? length() : n;
#pragma GCC unroll 8
      for (int j = 0; j < links; ++j) {
        const S m(robot.arms[k].links[j].mass);
        const Vec2<S>& r = d.com_position[k][j];
        const Vec2<S> ma = m * PointBiasAcceleration(d, BodyId{k, j}, r);
        c(0) += ma.x();
        c(1) += ma.y();
        c(2) += Cross(Vec2<S>(r - d.base_position), ma);
#pragma GCC unroll 8
        for (int i = 0; i <= j; ++i)
          c(offset + i) += Cross(Vec2<S>(r - d.joint_position[k][i]), ma);
      }
    });
  }
}

// Kinetic energy from the body velocities (independent of H: the tests compare the two).
template <typename S>
S KineticEnergy(const Robot& robot, const RobotData<S>& d) {
  S t = S(0.5 * robot.base.mass) * d.base_velocity.squaredNorm() +
        S(0.5 * robot.base.inertia) * d.base_rate * d.base_rate;
  for (int k = 0; k < kNumArms; ++k) {
    for (int j = 0; j < robot.NumLinks(k); ++j) {
      const Link& link = robot.arms[k].links[j];
      t += S(0.5 * link.mass) * d.com_velocity[k][j].squaredNorm() +
           S(0.5 * link.inertia) * d.link_rate[k][j] * d.link_rate[k][j];
    }
  }
  return t;
}

template <typename S>
Vec2<S> LinearMomentum(const Robot& robot, const RobotData<S>& d) {
  Vec2<S> p = S(robot.base.mass) * d.base_velocity;
  for (int k = 0; k < kNumArms; ++k) {
    for (int j = 0; j < robot.NumLinks(k); ++j) {
      p += S(robot.arms[k].links[j].mass) * d.com_velocity[k][j];
    }
  }
  return p;
}

// Angular momentum about the inertial origin.
template <typename S>
S AngularMomentum(const Robot& robot, const RobotData<S>& d) {
  S l = S(robot.base.mass) * Cross(d.base_position, d.base_velocity) +
        S(robot.base.inertia) * d.base_rate;
  for (int k = 0; k < kNumArms; ++k) {
    for (int j = 0; j < robot.NumLinks(k); ++j) {
      const Link& link = robot.arms[k].links[j];
      l += S(link.mass) * Cross(d.com_position[k][j], d.com_velocity[k][j]) +
           S(link.inertia) * d.link_rate[k][j];
    }
  }
  return l;
}

template <typename S>
Vec2<S> CenterOfMass(const Robot& robot, const RobotData<S>& d) {
  Vec2<S> s = S(robot.base.mass) * d.base_position;
  for (int k = 0; k < kNumArms; ++k) {
    for (int j = 0; j < robot.NumLinks(k); ++j) {
      s += S(robot.arms[k].links[j].mass) * d.com_position[k][j];
    }
  }
  return s / S(robot.TotalMass());
}

// The tips' task Jacobian split into base and joint parts: the 6 task rates are
// [v_tip_0; omega_last_0; v_tip_1; omega_last_1] = Jb [v0; theta0_dot] + Jm phi_dot.
template <typename S>
struct TipJacobians {
  Eigen::Matrix<S, 6, 3> base;                                           // J_b
  Eigen::Matrix<S, 6, Eigen::Dynamic, 0, 6, 2 * kMaxLinksPerArm> joints;  // J_m
  // Generalised Jacobian under zero chaser momentum, J_g = J_m - J_b H_b^-1 H_bm.
  Eigen::Matrix<S, 6, Eigen::Dynamic, 0, 6, 2 * kMaxLinksPerArm> generalized;
  // H_b^-1 (3x3), kept for momentum compensation: base rates = H_b^-1 (l_b - H_bm phi_dot).
  Eigen::Matrix<S, 3, 3> base_inertia_inverse;
};

// Needs ForwardKinematics and ComputeMassMatrix.
// Written out rather than through PointJacobian and Eigen products of dynamic blocks: the
// rows of J_b are (1, 0, a), (0, 1, b), (0, 0, 1) for each tip, so J_b C with C = H_b^-1 H_bm
// is a few scaled rows of C. The controller and the singularity check call this at every
// state derivative and output point.
template <typename S>
void ComputeTipJacobians(const Robot& robot, const RobotData<S>& d, TipJacobians<S>& out) {
  const int n = robot.NumJoints();
  out.joints.setZero(6, n);
  out.base.setZero();
  std::array<Vec2<S>, kNumArms> lever;  // z x (P - r0): the tip's column for theta0
  for (int k = 0; k < kNumArms; ++k) {
    const Vec2<S>& tip = d.tip_position[k];
    lever[k] = Perp(Vec2<S>(tip - d.base_position));
    out.base(3 * k, 0) = S(1);
    out.base(3 * k + 1, 1) = S(1);
    out.base(3 * k, 2) = lever[k].x();
    out.base(3 * k + 1, 2) = lever[k].y();
    out.base(3 * k + 2, 2) = S(1);
    const int offset = robot.JointOffset(k) - kBaseDof;
    for (int i = 0; i < robot.NumLinks(k); ++i) {
      const Vec2<S> column = Perp(Vec2<S>(tip - d.joint_position[k][i]));
      out.joints(3 * k, offset + i) = column.x();
      out.joints(3 * k + 1, offset + i) = column.y();
      out.joints(3 * k + 2, offset + i) = S(1);
    }
  }
  const Eigen::Matrix<S, 3, 3> Hb = d.mass_matrix.template topLeftCorner<3, 3>();
  out.base_inertia_inverse = Hb.inverse();
  out.generalized.resize(6, n);
  for (int j = 0; j < n; ++j) {
    // Column j of C = H_b^-1 H_bm.
    Eigen::Matrix<S, 3, 1> c;
    for (int r = 0; r < 3; ++r) {
      c(r) = out.base_inertia_inverse(r, 0) * d.mass_matrix(0, kBaseDof + j) +
             out.base_inertia_inverse(r, 1) * d.mass_matrix(1, kBaseDof + j) +
             out.base_inertia_inverse(r, 2) * d.mass_matrix(2, kBaseDof + j);
    }
    for (int k = 0; k < kNumArms; ++k) {
      out.generalized(3 * k, j) = out.joints(3 * k, j) - c(0) - lever[k].x() * c(2);
      out.generalized(3 * k + 1, j) = out.joints(3 * k + 1, j) - c(1) - lever[k].y() * c(2);
      out.generalized(3 * k + 2, j) = out.joints(3 * k + 2, j) - c(2);
    }
  }
}

}  // namespace recap::dynamics
