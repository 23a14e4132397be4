// The paper's motion tracking law (Eqs. 9-16) in the vector form of MODEL.md 5.3.
//
// For the tracking arm with tip centre p_h, side sigma (-1 arm 1, +1 arm 2):
//   x_p = p_t + sigma (r_t + r_e) R(theta_A) e(theta_p)   aim point of the tip centre
// where theta_A is the angle of the approach axis a (MODEL.md 5.1a: from arm 1's tip to
// arm 2's at t = 0), so that theta_p is measured in the frame the approach defines and a
// rigid rotation of the whole scene leaves the outcome unchanged.
//   u   = v_t / |v_t|, u_perp = z x u                      predicted path l_t(s) = x_p + s u
//   nu  = sign((x_p - p_h) . u_perp)  (+1 on the path)
//   d   = -cos(theta_h) u + nu sin(theta_h) u_perp         hand path, against u, towards l_t
//   Q   = p_h + lambda d, lambda = |(x_p - p_h) . u_perp| / sin(theta_h)   confluence point
//   |v| = min(v_max, k_h lambda / max(|Q - x_p|, eta) |v_t|)
// and, when the target is too slow to predict a path (rule 8), the tip heads for x_p at
// the approach speed: v = |v_a| (x_p - p_h) / max(|x_p - p_h|, eta).
//
// These functions see only what a real robot measures: the target's position, velocity
// and radius, and the robot's own tip. They are pure and allocate nothing. They are
// templates on the scalar so that the capture ODE's exact Jacobian (forward-mode Jets,
// planner/src/capture_ode.h) differentiates the same code that runs.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "recap/dynamics/kinematics.h"
#include "recap/planner/scenario.h"

namespace recap::planner {

template <typename S>
struct BasicTrackingInput {
  int side = 1;                                              // sigma
  dynamics::Vec2<S> tip = dynamics::Vec2<S>::Zero();         // p_h
  dynamics::Vec2<S> target_position = dynamics::Vec2<S>::Zero();  // measured p_t
  dynamics::Vec2<S> target_velocity = dynamics::Vec2<S>::Zero();  // measured v_t
  double target_radius = 0.0;                                // r_t
  double tip_radius = 0.0;                                   // r_e
  // a: x axis of the approach frame Sigma_A in Sigma_I (unit; (1, 0) in the paper's scenes).
  Eigen::Vector2d approach_axis = Eigen::Vector2d::UnitX();
  bool predict_path = true;  // false: rule 8 (target slower than v_min at the last decision)
};
using TrackingInput = BasicTrackingInput<double>;

template <typename S>
struct BasicTrackingCommand {
  dynamics::Vec2<S> velocity = dynamics::Vec2<S>::Zero();    // commanded tip velocity
  dynamics::Vec2<S> aim_point = dynamics::Vec2<S>::Zero();   // x_p
  dynamics::Vec2<S> confluence = dynamics::Vec2<S>::Zero();  // Q (rules 3-7 only)
  dynamics::Vec2<S> direction = dynamics::Vec2<S>::Zero();   // d (rules 3-7) or towards x_p
  S lambda = S(0);
  bool predicted = false;
};
using TrackingCommand = BasicTrackingCommand<double>;

// Side of an arm in the tracking law: -1 for arm 0 (the paper's arm 1, left), +1 for arm 1.
inline int TrackingSide(int arm) { return arm == 0 ? -1 : 1; }

template <typename S>
dynamics::Vec2<S> AimPoint(const BasicTrackingInput<S>& in, const ControlParams& params) {
  // R(theta_A) e(theta_p) = cos(theta_p) a + sin(theta_p) (z x a).
  const Eigen::Vector2d& a = in.approach_axis;
  const Eigen::Vector2d direction =
      std::cos(params.theta_p) * a + std::sin(params.theta_p) * Eigen::Vector2d(-a.y(), a.x());
  return in.target_position +
         (in.side * (in.target_radius + in.tip_radius) * direction).template cast<S>();
}

template <typename S>
BasicTrackingCommand<S> TrackingLaw(const BasicTrackingInput<S>& in, const ControlParams& params) {
  using std::abs;
  using std::max;
  using std::min;
  BasicTrackingCommand<S> cmd;
  cmd.aim_point = AimPoint(in, params);
  const S target_speed = in.target_velocity.norm();
  if (!in.predict_path || target_speed == 0.0) {
    const dynamics::Vec2<S> to_aim = cmd.aim_point - in.tip;
    cmd.direction = to_aim / max(S(to_aim.norm()), S(params.eta));
    cmd.velocity = params.approach_speed * cmd.direction;
    return cmd;
  }
  const dynamics::Vec2<S> u = in.target_velocity / target_speed;
  const dynamics::Vec2<S> u_perp = dynamics::Perp(u);
  const S cross_offset = (cmd.aim_point - in.tip).dot(u_perp);
  const double nu = cross_offset >= 0.0 ? 1.0 : -1.0;
  cmd.direction = -std::cos(params.theta_h) * u + nu * std::sin(params.theta_h) * u_perp;
  cmd.lambda = abs(cross_offset) / std::sin(params.theta_h);
  cmd.confluence = in.tip + cmd.lambda * cmd.direction;
  const S distance_to_q = max(S((cmd.confluence - cmd.aim_point).norm()), S(params.eta));
  const S speed = min(S(params.v_max), params.k_h * cmd.lambda / distance_to_q * target_speed);
  cmd.velocity = speed * cmd.direction;
  cmd.predicted = true;
  return cmd;
}

}  // namespace recap::planner
