// The tracking law's vector form (MODEL.md 5.3) against the paper's slope form, and its
// geometric properties.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "recap/planner/tracking_law.h"

namespace recap::planner {
namespace {

// The slope form of Eqs. 10-14: the predicted line through x_p with slope a_t = vy/vx,
// the hand line through p_h with slope a_h = tan(beta - nu theta_h) (beta the direction of
// v_t), Q their intersection from the two slope equations, the hand moving from p_h to Q
// with speed k_h |Q - p_h| / |Q - x_p| |v_t|. Defined when vx != 0 and the hand line is
// not vertical.
struct SlopeForm {
  Eigen::Vector2d q, velocity;
};

SlopeForm PaperSlopeForm(const TrackingInput& in, const ControlParams& p) {
  const Eigen::Vector2d x_p = AimPoint(in, p);
  const double a_t = in.target_velocity.y() / in.target_velocity.x();
  const double beta = std::atan2(in.target_velocity.y(), in.target_velocity.x());
  // Which side of the predicted line the hand is on (above or below it, in slope terms,
  // flipped when the target moves towards -x) decides which way it turns.
  const Eigen::Vector2d rel = x_p - in.tip;
  const double side = (rel.y() - a_t * rel.x()) * (in.target_velocity.x() > 0 ? 1.0 : -1.0);
  const double nu = side >= 0 ? 1.0 : -1.0;
  const double a_h = std::tan(beta - nu * p.theta_h);
  // y = a_t (x - x_p) + y_p and y = a_h (x - x_h) + y_h.
  const double xq = (a_t * x_p.x() - a_h * in.tip.x() + in.tip.y() - x_p.y()) / (a_t - a_h);
  const double yq = a_t * (xq - x_p.x()) + x_p.y();
  SlopeForm s;
  s.q = Eigen::Vector2d(xq, yq);
  const Eigen::Vector2d to_q = s.q - in.tip;
  const double speed = std::min(p.v_max, p.k_h * to_q.norm() /
                                             std::max((s.q - x_p).norm(), p.eta) *
                                             in.target_velocity.norm());
  s.velocity = speed * to_q.normalized();
  return s;
}

// The paper's disc (r_t = 0.35 m) at target_position moving with target_velocity, and the
// tip (r_e = 0.1 m) of the arm on `side` at `tip`.
TrackingInput PaperInput(int side, const Eigen::Vector2d& target_position,
                         const Eigen::Vector2d& target_velocity, const Eigen::Vector2d& tip) {
  TrackingInput in;
  in.side = side;
  in.target_radius = 0.35;
  in.tip_radius = 0.1;
  in.target_position = target_position;
  in.target_velocity = target_velocity;
  in.tip = tip;
  return in;
}

TEST(TrackingLaw, VectorFormEqualsSlopeFormWhereDefined) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ControlParams p;
  int compared = 0;
  for (int i = 0; i < 2000; ++i) {
    p.theta_h = (5.0 + 80.0 * (0.5 + 0.5 * u(rng))) * M_PI / 180;
    p.theta_p = 30.0 * u(rng) * M_PI / 180;
    p.k_h = 1.0 + 10.0 * (0.5 + 0.5 * u(rng));
    p.v_max = 1e9;  // compare the unclamped laws
    // Drawn in this order: side, target position, tip offset, target velocity.
    const int side = u(rng) > 0 ? 1 : -1;
    const double px = u(rng), py = 1.2 + u(rng);
    const double dx = 0.8 * u(rng), dy = 0.8 * u(rng);
    const double vx = 0.05 * u(rng), vy = 0.05 * u(rng);
    const TrackingInput in = PaperInput(side, Eigen::Vector2d(px, py), Eigen::Vector2d(vx, vy),
                                        Eigen::Vector2d(px + dx, py + dy));
    if (std::abs(in.target_velocity.x()) < 1e-3) continue;  // slope undefined
    const SlopeForm slope = PaperSlopeForm(in, p);
    const TrackingCommand v = TrackingLaw(in, p);
    if (!std::isfinite(slope.q.norm()) || (slope.q - v.aim_point).norm() < 1e-3 ||
        v.lambda < 1e-6 || v.lambda > 1e3) {
      continue;  // the slope form degenerates where the lines are (nearly) parallel
    }
    ++compared;
    EXPECT_LT((v.confluence - slope.q).norm(), 1e-9 * (1 + v.lambda)) << i;
    EXPECT_LT((v.velocity - slope.velocity).norm(), 1e-9 * (1 + slope.velocity.norm())) << i;
  }
  EXPECT_GT(compared, 1000);
}

TEST(TrackingLaw, AimPointsOfTheTwoArmsAreDiametricallyOpposite) {
  ControlParams p;
  p.theta_p = 0.3;
  TrackingInput in =
      PaperInput(-1, Eigen::Vector2d(0.1, 1.2), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero());
  const Eigen::Vector2d a = AimPoint(in, p);
  in.side = 1;
  const Eigen::Vector2d b = AimPoint(in, p);
  EXPECT_LT((0.5 * (a + b) - in.target_position).norm(), 1e-15);
  EXPECT_NEAR((a - b).norm(), 2 * 0.45, 1e-15);
}

TEST(TrackingLaw, ConfluencePointLiesOnThePredictedPath) {
  ControlParams p;
  // The target moves vertically: the slope form is undefined.
  const TrackingInput in = PaperInput(1, Eigen::Vector2d(0.0, 1.2), Eigen::Vector2d(0.0, 0.02),
                                      Eigen::Vector2d(0.6, 1.3));
  const TrackingCommand c = TrackingLaw(in, p);
  ASSERT_TRUE(c.predicted);
  const Eigen::Vector2d u = in.target_velocity.normalized();
  const Eigen::Vector2d rel = c.confluence - c.aim_point;
  EXPECT_NEAR(rel.x() * u.y() - rel.y() * u.x(), 0.0, 1e-12);
  // The hand path makes the angle theta_h with the path and moves against the target.
  EXPECT_NEAR(std::acos(-c.direction.dot(u)), p.theta_h, 1e-12);
}

TEST(TrackingLaw, GainAboveOneReachesTheConfluencePointFirst) {
  ControlParams p;
  p.v_max = 1e9;
  const TrackingInput in = PaperInput(-1, Eigen::Vector2d(0.0, 1.2), Eigen::Vector2d(0.03, -0.01),
                                      Eigen::Vector2d(-0.7, 1.0));
  for (double k_h : {1.0, 2.0, 10.0}) {
    p.k_h = k_h;
    const TrackingCommand c = TrackingLaw(in, p);
    const double hand_time = c.lambda / c.velocity.norm();
    const double target_time = (c.confluence - c.aim_point).norm() / in.target_velocity.norm();
    EXPECT_NEAR(hand_time * k_h, target_time, 1e-9 * target_time);
  }
}

TEST(TrackingLaw, SlowTargetRuleHeadsForTheAimPointAtApproachSpeed) {
  ControlParams p;
  TrackingInput in =
      PaperInput(1, Eigen::Vector2d(0.0, 1.2), Eigen::Vector2d::Zero(), Eigen::Vector2d(0.6, 1.25));
  in.predict_path = false;
  const TrackingCommand c = TrackingLaw(in, p);
  EXPECT_FALSE(c.predicted);
  EXPECT_NEAR(c.velocity.norm(), p.approach_speed, 1e-15);
  EXPECT_NEAR(c.velocity.normalized().dot((c.aim_point - in.tip).normalized()), 1.0, 1e-12);
}

TEST(TrackingLaw, CommandedSpeedIsClampedToVmax) {
  ControlParams p;
  const TrackingInput in = PaperInput(1, Eigen::Vector2d(0.0, 1.2), Eigen::Vector2d(-0.5, 0.0),
                                      Eigen::Vector2d(1.5, 2.0));
  const TrackingCommand c = TrackingLaw(in, p);
  EXPECT_NEAR(c.velocity.norm(), p.v_max, 1e-15);
}

}  // namespace
}  // namespace recap::planner
