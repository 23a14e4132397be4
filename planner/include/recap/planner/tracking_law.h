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
// and radius, and the robot's own tip. They are pure and allocate nothing.
#pragma once

#include <Eigen/Core>

#include "recap/planner/scenario.h"

namespace recap::planner {

struct TrackingInput {
  int side = 1;                                       // sigma
  Eigen::Vector2d tip = Eigen::Vector2d::Zero();      // p_h
  Eigen::Vector2d target_position = Eigen::Vector2d::Zero();  // measured p_t
  Eigen::Vector2d target_velocity = Eigen::Vector2d::Zero();  // measured v_t
  double target_radius = 0.0;                         // r_t
  double tip_radius = 0.0;                            // r_e
  // a: x axis of the approach frame Sigma_A in Sigma_I (unit; (1, 0) in the paper's scenes).
  Eigen::Vector2d approach_axis = Eigen::Vector2d::UnitX();
  bool predict_path = true;  // false: rule 8 (target slower than v_min at the last decision)
};

struct TrackingCommand {
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // commanded tip velocity
  Eigen::Vector2d aim_point = Eigen::Vector2d::Zero();  // x_p
  Eigen::Vector2d confluence = Eigen::Vector2d::Zero();  // Q (rules 3-7 only)
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();  // d (rules 3-7) or towards x_p
  double lambda = 0.0;
  bool predicted = false;
};

// Side of an arm in the tracking law: -1 for arm 0 (the paper's arm 1, left), +1 for arm 1.
inline int TrackingSide(int arm) { return arm == 0 ? -1 : 1; }

Eigen::Vector2d AimPoint(const TrackingInput& in, const ControlParams& params);
TrackingCommand TrackingLaw(const TrackingInput& in, const ControlParams& params);

}  // namespace recap::planner
