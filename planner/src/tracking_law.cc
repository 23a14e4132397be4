#include "recap/planner/tracking_law.h"

#include <algorithm>
#include <cmath>

namespace recap::planner {
namespace {

Eigen::Vector2d Perp(const Eigen::Vector2d& v) { return Eigen::Vector2d(-v.y(), v.x()); }

}  // namespace

Eigen::Vector2d AimPoint(const TrackingInput& in, const ControlParams& params) {
  // R(theta_A) e(theta_p) = cos(theta_p) a + sin(theta_p) (z x a).
  const Eigen::Vector2d& a = in.approach_axis;
  const Eigen::Vector2d direction = std::cos(params.theta_p) * a + std::sin(params.theta_p) * Perp(a);
  return in.target_position + in.side * (in.target_radius + in.tip_radius) * direction;
}

TrackingCommand TrackingLaw(const TrackingInput& in, const ControlParams& params) {
  TrackingCommand cmd;
  cmd.aim_point = AimPoint(in, params);
  const double target_speed = in.target_velocity.norm();
  if (!in.predict_path || target_speed == 0.0) {
    const Eigen::Vector2d to_aim = cmd.aim_point - in.tip;
    cmd.direction = to_aim / std::max(to_aim.norm(), params.eta);
    cmd.velocity = params.approach_speed * cmd.direction;
    return cmd;
  }
  const Eigen::Vector2d u = in.target_velocity / target_speed;
  const Eigen::Vector2d u_perp = Perp(u);
  const double cross_offset = (cmd.aim_point - in.tip).dot(u_perp);
  const double nu = cross_offset >= 0.0 ? 1.0 : -1.0;
  cmd.direction = -std::cos(params.theta_h) * u + nu * std::sin(params.theta_h) * u_perp;
  cmd.lambda = std::abs(cross_offset) / std::sin(params.theta_h);
  cmd.confluence = in.tip + cmd.lambda * cmd.direction;
  const double distance_to_q = std::max((cmd.confluence - cmd.aim_point).norm(), params.eta);
  const double speed =
      std::min(params.v_max, params.k_h * cmd.lambda / distance_to_q * target_speed);
  cmd.velocity = speed * cmd.direction;
  cmd.predicted = true;
  return cmd;
}

}  // namespace recap::planner
