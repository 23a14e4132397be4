// The whole system: chaser, target and the joint-servo reference angles, and its
// state derivative (MODEL.md Sections 3-5.5).
//
// State layout (StateSize(robot) entries, see StateLayout):
//   [ q (Dof) | qd (Dof) | p_t (2) | theta_t | v_t (2) | omega_t | phi_ref (NumJoints) ]
//
// Equations:
//   H(q) qdd + c(q, qd) = [0, 0, 0, tau] - sum_k J_P,k^T F_P,k
//   m_t v_t_dot = sum_k F_P,k,   I_t omega_t_dot = sum_k (P_k - p_t) x F_P,k
//   phi_ref_dot = phi_ref_rate (the controller's commanded joint rates)
//
// The caller (planner/) supplies the joint torques and reference rates; this layer knows
// nothing of the controller. EvaluateSystem and ComputeStateDerivative allocate nothing.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>
#include <utility>

#include "recap/dynamics/contact.h"
#include "recap/dynamics/dynamics.h"
#include "recap/dynamics/small_ldlt.h"

namespace recap::dynamics {

struct StateLayout {
  explicit StateLayout(const Robot& robot)
      : dof(robot.Dof()),
        joints(robot.NumJoints()),
        q(0),
        qd(dof),
        target_position(2 * dof),
        target_angle(2 * dof + 2),
        target_velocity(2 * dof + 3),
        target_rate(2 * dof + 5),
        phi_ref(2 * dof + 6),
        size(2 * dof + 6 + joints) {}
  int dof, joints;
  int q, qd, target_position, target_angle, target_velocity, target_rate, phi_ref, size;
};

// Everything a state derivative computes, kept for the caller (controller, metrics, output).
template <typename S>
struct SystemData {
  explicit SystemData(const Robot& robot) : robot(robot), layout(robot) {
    qdd.setZero(robot.Dof());
    generalized_force.setZero(robot.Dof());
  }
  RobotData<S> robot;
  StateLayout layout;
  Vec2<S> target_position, target_velocity;
  S target_angle, target_rate;
  std::array<ContactForce<S>, kNumArms> contact;
  VecN<S> generalized_force;  // [0, 0, 0, tau] - sum_k J_P,k^T F_P,k
  VecN<S> qdd;
  Vec2<S> target_acceleration;
  S target_angular_acceleration;
  MatN<S> cholesky;  // scratch of SolveMassMatrix (L of H = L L^T where it is used)
};

// Solves A x = b for a symmetric positive definite A (its lower triangle is read) by
// Cholesky in plain loops, with L (lower triangle) left in `factor`; `x` holds b on entry.
// Eigen's LLT on these dynamic-size matrices calls a general matrix-vector kernel for each
// column, which for the paper's 9 x 9 H cost about five times the arithmetic. A matrix that
// is not positive definite gives a non-finite x (the right-hand side's callers reject it).
template <typename S>
void SolveSymmetricPositiveDefinite(const MatN<S>& a, MatN<S>& factor, VecN<S>& x) {
  using std::sqrt;
  // int indices bounded by the storage's kMaxDof: with Eigen::Index and Jets, GCC 12 warns of
  // an overflow in the inner loops that cannot happen (-Waggressive-loop-optimizations).
  const int n = std::min(static_cast<int>(a.rows()), kMaxDof);
  factor = a;
  // Column-major through plain pointers: element (i, j) at f[i + j n].
  S* f = factor.data();
  S* v = x.data();
  // Right-looking: each column scaled by its pivot, then subtracted from the trailing lower
  // triangle a column at a time (contiguous, so the inner loops vectorise).
  for (int j = 0; j < n; ++j) {
    S* column_j = f + j * n;
    const S d = sqrt(column_j[j]);
    column_j[j] = d;
    for (int i = j + 1; i < n; ++i) column_j[i] /= d;
    for (int c = j + 1; c < n; ++c) {
      S* __restrict column_c = f + c * n;  // never column j
      const S l = column_j[c];
      for (int i = c; i < n; ++i) column_c[i] -= column_j[i] * l;
    }
  }
  for (int k = 0; k < n; ++k) {  // L y = b, a column at a time
    const S* column = f + k * n;
    v[k] /= column[k];
    const S y = v[k];
    for (int i = k + 1; i < n; ++i) v[i] -= column[i] * y;
  }
  for (int i = n - 1; i >= 0; --i) {  // L^T x = y: row i of L^T is column i of L
    const S* column = f + i * n;
    S s = v[i];
    for (int k = i + 1; k < n; ++k) s -= column[k] * v[k];
    v[i] = s / column[i];
  }
}

namespace internal {

// H x = b for the mass matrix of a robot with arms of N1 and N2 links: H is an arrowhead,
//   [ H_bb  H_b1  H_b2 ]
//   [ H_1b  H_11   0   ]    (no link is on both arms),
//   [ H_2b   0    H_22 ]
// so the arms are eliminated first (two small L D L^T factorisations and their solves)
// and the base's 3 x 3 Schur complement last. In fixed sizes: about a quarter of the
// instructions of the general Cholesky on the paper's 9 x 9. Reads H's lower triangle only.
template <int N1, int N2>
void SolveArrowheadOfSizes(const MatN<double>& h, VecN<double>& x) {
  // With H_aa = L_a D_a L_a^T, W_a = L_a^-1 H_ab and V_a = D_a^-1 W_a for each arm a:
  //   S = H_bb - sum W_a^T V_a,  S x_b = b_b - sum W_a^T D_a^-1 L_a^-1 b_a,
  //   x_a = L_a^-T (D_a^-1 L_a^-1 b_a - V_a x_b).
  constexpr int B = kBaseDof;
  Eigen::Matrix<double, N1, N1> l1 = h.template block<N1, N1>(B, B);
  Eigen::Matrix<double, N2, N2> l2 = h.template block<N2, N2>(B + N1, B + N1);
  Eigen::Matrix<double, N1, 1> d1;  // 1 / (D_1)_jj
  Eigen::Matrix<double, N2, 1> d2;
  LdltInPlace(l1, d1);
  LdltInPlace(l2, d2);
  Eigen::Matrix<double, N1, B> w1 = h.template block<N1, B>(B, 0);
  Eigen::Matrix<double, N2, B> w2 = h.template block<N2, B>(B + N1, 0);
  UnitLowerSolveInPlace(l1, w1);
  UnitLowerSolveInPlace(l2, w2);
  const Eigen::Matrix<double, N1, B> v1 = d1.asDiagonal() * w1;
  const Eigen::Matrix<double, N2, B> v2 = d2.asDiagonal() * w2;
  Eigen::Matrix<double, B, B> schur;  // H_bb - H_b1 H_11^-1 H_1b - H_b2 H_22^-1 H_2b
  for (int j = 0; j < B; ++j)
    for (int i = j; i < B; ++i)
      schur(i, j) = h(i, j) - w1.col(i).dot(v1.col(j)) - w2.col(i).dot(v2.col(j));
  Eigen::Matrix<double, B, 1> d_schur;
  LdltInPlace(schur, d_schur);
  Eigen::Matrix<double, N1, 1> y1 = x.template segment<N1>(B);
  Eigen::Matrix<double, N2, 1> y2 = x.template segment<N2>(B + N1);
  UnitLowerSolveInPlace(l1, y1);
  UnitLowerSolveInPlace(l2, y2);
  y1 = y1.cwiseProduct(d1);
  y2 = y2.cwiseProduct(d2);
  Eigen::Matrix<double, B, 1> base = x.template head<B>();
  base -= w1.transpose() * y1;
  base -= w2.transpose() * y2;
  LdltSolveInPlace(schur, d_schur, base);
  y1 -= v1 * base;
  y2 -= v2 * base;
  UnitUpperSolveInPlace(l1, y1);
  UnitUpperSolveInPlace(l2, y2);
  x.template head<B>() = base;
  x.template segment<N1>(B) = y1;
  x.template segment<N2>(B + N1) = y2;
}

// The arm lengths compiled by arms: up to 4 links each (the paper's 3 + 3 and 4 + 3 of
// scenarios/asymmetric-arms.toml among them); longer arms take the general Cholesky, which
// keeps the build time of the files that instantiate the state derivative.
inline constexpr int kArrowheadMaxLinks = 4;

template <int N1, int... N2>
bool SolveArrowheadSecond(int n2, const MatN<double>& h, VecN<double>& x,
                          std::integer_sequence<int, N2...>) {
  return ((n2 == N2 + 1 ? (SolveArrowheadOfSizes<N1, N2 + 1>(h, x), true) : false) || ...);
}
template <int... N1>
bool SolveArrowhead(int n1, int n2, const MatN<double>& h, VecN<double>& x,
                    std::integer_sequence<int, N1...>) {
  return ((n1 == N1 + 1 ? SolveArrowheadSecond<N1 + 1>(
                              n2, h, x, std::make_integer_sequence<int, kArrowheadMaxLinks>())
                        : false) ||
          ...);
}

}  // namespace internal

// H qdd = r for the robot's mass matrix H (x holds r on entry): by arms for doubles and arms
// of up to internal::kArrowheadMaxLinks links (internal::SolveArrowheadOfSizes), else
// SolveSymmetricPositiveDefinite with `factor`.
template <typename S>
void SolveMassMatrix(const Robot& robot, const MatN<S>& h, MatN<S>& factor, VecN<S>& x) {
  static_assert(kNumArms == 2, "the arrowhead has two arms");
  if constexpr (std::is_same_v<S, double>) {
    if (internal::SolveArrowhead(robot.NumLinks(0), robot.NumLinks(1), h, x,
                                 std::make_integer_sequence<int, internal::kArrowheadMaxLinks>())) {
      return;
    }
  }
  SolveSymmetricPositiveDefinite(h, factor, x);
}

// Step 1a: kinematics of the chaser, unpacking of the target and the contact forces (no H,
// no c): what the contact forces, the controller's inputs and the peaks need.
// `positions_ready`: data.robot already holds ForwardKinematics at these positions (any
// velocities); only the velocities are computed.
template <typename S, typename DerivedX>
void EvaluateContacts(const Model& model, const std::array<bool, kNumArms>& contact_active,
                      const Eigen::MatrixBase<DerivedX>& x, SystemData<S>& data,
                      bool positions_ready = false) {
  const Robot& robot = model.robot;
  const StateLayout& L = data.layout;
  if (positions_ready) {
    UpdateVelocities(robot, x.segment(L.qd, L.dof), data.robot);
  } else {
    ForwardKinematics(robot, x.segment(L.q, L.dof), x.segment(L.qd, L.dof), data.robot);
  }
  data.target_position = x.template segment<2>(L.target_position);
  data.target_angle = x(L.target_angle);
  data.target_velocity = x.template segment<2>(L.target_velocity);
  data.target_rate = x(L.target_rate);
  const ContactParams<S> params = CastContactParams<S>(model.contact);
  for (int k = 0; k < kNumArms; ++k) {
    const int last = robot.NumLinks(k) - 1;
    data.contact[k] = ComputeContactForce(
        params, S(model.target.radius), S(robot.arms[k].tip_radius), data.target_position,
        data.target_velocity, data.target_rate, data.robot.tip_position[k],
        data.robot.tip_velocity[k], data.robot.link_rate[k][last], contact_active[k]);
  }
}

// Step 1: EvaluateContacts, then H and c.
// After this, the controller can read data (tips, Jacobians, H) to compute tau.
// `mass_matrix_ready`: data.robot already holds ForwardKinematics and H at these positions
// (the caller computed them, e.g. to find the base velocity); only the velocities and c are
// then computed.
template <typename S, typename DerivedX>
void EvaluateSystem(const Model& model, const std::array<bool, kNumArms>& contact_active,
                    const Eigen::MatrixBase<DerivedX>& x, SystemData<S>& data,
                    bool mass_matrix_ready = false) {
  EvaluateContacts(model, contact_active, x, data, /*positions_ready=*/mass_matrix_ready);
  if (mass_matrix_ready) {
    ComputeVelocityTerm(model.robot, data.robot);
  } else {
    ComputeMassMatrix(model.robot, data.robot);
  }
}

// Step 2: accelerations for the given joint torques (NumJoints) and reference rates, and
// the state derivative. Needs EvaluateSystem first.
template <typename S, typename DerivedTau, typename DerivedRate, typename DerivedXdot>
void ComputeStateDerivative(const Model& model, const Eigen::MatrixBase<DerivedTau>& tau,
                            const Eigen::MatrixBase<DerivedRate>& phi_ref_rate,
                            SystemData<S>& data,
                            Eigen::MatrixBase<DerivedXdot> const& xdot_out) {
  auto& xdot = const_cast<Eigen::MatrixBase<DerivedXdot>&>(xdot_out);
  const Robot& robot = model.robot;
  const StateLayout& L = data.layout;
  const RobotData<S>& rd = data.robot;
  auto& Q = data.generalized_force;
  Q.template head<3>().setZero();
  Q.tail(L.joints) = tau;
  Vec2<S> force_sum = Vec2<S>::Zero();
  S torque_sum = S(0);
  for (int k = 0; k < kNumArms; ++k) {
    const ContactForce<S>& c = data.contact[k];
    if (!c.active) continue;
    // -J_P^T F_P for the point P of the last link: each column of J_P is z x (P - pivot),
    // and (z x r) . F = r x F.
    const Vec2<S>& F = c.force;
    const Vec2<S>& P = c.kin.point;
    Q(0) -= F.x();
    Q(1) -= F.y();
    Q(2) -= Cross(Vec2<S>(P - rd.base_position), F);
    const int offset = robot.JointOffset(k);
    for (int i = 0; i < robot.NumLinks(k); ++i) {
      Q(offset + i) -= Cross(Vec2<S>(P - rd.joint_position[k][i]), F);
    }
    force_sum += F;
    torque_sum += c.target_torque;
  }
  data.qdd = Q - rd.bias;
  SolveMassMatrix(robot, rd.mass_matrix, data.cholesky, data.qdd);
  data.target_acceleration = force_sum / S(model.target.mass);
  data.target_angular_acceleration = torque_sum / S(model.target.inertia);

  xdot.segment(L.q, L.dof) = rd.qd;
  xdot.segment(L.qd, L.dof) = data.qdd;
  xdot.template segment<2>(L.target_position) = data.target_velocity;
  xdot(L.target_angle) = data.target_rate;
  xdot.template segment<2>(L.target_velocity) = data.target_acceleration;
  xdot(L.target_rate) = data.target_angular_acceleration;
  xdot.segment(L.phi_ref, L.joints) = phi_ref_rate;
}

// Conserved and balance quantities of the whole system (needs EvaluateSystem).
template <typename S>
struct SystemBalance {
  Vec2<S> linear_momentum;  // chaser + target
  S angular_momentum;       // about the inertial origin
  Vec2<S> chaser_linear_momentum, target_linear_momentum;
  S chaser_angular_momentum, target_angular_momentum;
  S kinetic_energy;         // chaser + target
  S contact_potential;      // elastic energy in active contacts
  S contact_dissipation;    // power dissipated by the contacts (>= 0)
};

template <typename S>
SystemBalance<S> ComputeBalance(const Model& model, const SystemData<S>& data) {
  SystemBalance<S> b;
  const Robot& robot = model.robot;
  b.chaser_linear_momentum = LinearMomentum(robot, data.robot);
  b.chaser_angular_momentum = AngularMomentum(robot, data.robot);
  const S mt(model.target.mass), it(model.target.inertia);
  b.target_linear_momentum = mt * data.target_velocity;
  b.target_angular_momentum =
      mt * Cross(data.target_position, data.target_velocity) + it * data.target_rate;
  b.linear_momentum = b.chaser_linear_momentum + b.target_linear_momentum;
  b.angular_momentum = b.chaser_angular_momentum + b.target_angular_momentum;
  b.kinetic_energy = KineticEnergy(robot, data.robot) +
                     S(0.5) * mt * data.target_velocity.squaredNorm() +
                     S(0.5) * it * data.target_rate * data.target_rate;
  const ContactParams<S> params = CastContactParams<S>(model.contact);
  b.contact_potential = S(0);
  b.contact_dissipation = S(0);
  for (int k = 0; k < kNumArms; ++k) {
    b.contact_potential += ContactPotential(params, data.contact[k]);
    b.contact_dissipation += ContactDissipation(data.contact[k]);
  }
  return b;
}

// Power of the joint actuators, tau . phi_dot.
template <typename S, typename DerivedTau>
S ActuatorPower(const Robot& robot, const RobotData<S>& d,
                const Eigen::MatrixBase<DerivedTau>& tau) {
  return tau.dot(d.qd.tail(robot.NumJoints()));
}

}  // namespace recap::dynamics
