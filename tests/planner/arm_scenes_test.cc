// Chasers whose arms are not the paper's: two, four and five links per arm, and a four-link
// left arm with the paper's three-link right arm (scenarios/asymmetric-arms.toml). Each
// scene is the paper's simulation (MODEL.md 7.1) with other arms of the same total mass
// (56 kg), whose tips start where the paper's do, their last links along +x and -x, so
// that the tips face each other across the target. The checks are physical: the recorded
// tips are where the links put them, the centre of mass of chaser and target stays put
// (everything starts at rest), momentum is conserved, the tracking tip moves as the law
// says once the joint rates go through the kinematics, and relabelling the arms (the
// mirror image) changes nothing.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "recap/common/units.h"
#include "recap/dynamics/dynamics.h"
#include "recap/dynamics/kinematics.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using testing_support::kDeg;

std::vector<dynamics::Link> Rods(const std::vector<double>& lengths,
                                 const std::vector<double>& masses) {
  std::vector<dynamics::Link> links;
  for (size_t j = 0; j < lengths.size(); ++j) {
    const double l = lengths[j], m = masses[j];
    links.push_back({l, l / 2, m, m * l * l / 12});
  }
  return links;
}

std::vector<double> Radians(std::vector<double> degrees) {
  for (double& d : degrees) d *= kDeg;
  return degrees;
}

std::vector<double> Negated(std::vector<double> v) {
  for (double& x : v) x = -x;
  return v;
}

// The paper's simulation with arm 1 = (links1, phi1 [deg]) and arm 2 = (links2, phi2).
Scenario Scene(const std::string& name, const std::vector<dynamics::Link>& links1,
               const std::vector<double>& phi1, const std::vector<dynamics::Link>& links2,
               const std::vector<double>& phi2) {
  Scenario s = PaperSimulationScenario();
  s.name = name;
  s.model.robot.arms[0].links = links1;
  s.model.robot.arms[1].links = links2;
  s.initial.joint_angles = {Radians(phi1), Radians(phi2)};
  return s;
}

// Both arms alike, arm 2 the mirror image of arm 1.
Scenario SymmetricScene(const std::string& name, const std::vector<dynamics::Link>& links,
                        const std::vector<double>& phi1) {
  return Scene(name, links, phi1, links, Negated(phi1));
}

Scenario TwoLinkScene() {
  return SymmetricScene("two-link arms", Rods({0.8, 0.35}, {36, 20}), {27, -117});
}
Scenario FourLinkScene() {
  return SymmetricScene("four-link arms", Rods({0.4, 0.4, 0.35, 0.2}, {16, 16, 14, 10}),
                        {60, -50, -40, -60});
}
Scenario FiveLinkScene() {
  return SymmetricScene("five-link arms", Rods({0.35, 0.3, 0.3, 0.25, 0.15}, {14, 12, 12, 10, 8}),
                        {60, -30, -40, -40, -40});
}
Scenario AsymmetricFile() {
  return ScenarioDocument::FromFile(std::string(RECAP_SOURCE_DIR) +
                                    "/scenarios/asymmetric-arms.toml")
      .Build();
}

// MODEL.md 2, written out here: link j of arm k points along psi = theta0 + pi/2 + the sum
// of the joint angles up to j; joint 1 sits at r0 + R(theta0) b_k.
struct Pose {
  std::array<std::vector<Eigen::Vector2d>, 2> joints;  // p_k1 ... tip
  std::array<double, 2> tip_angle{0, 0};
  Eigen::Vector2d centre_of_mass = Eigen::Vector2d::Zero();
};
Pose Kinematics(const dynamics::Robot& robot, const Eigen::Vector3d& base,
                const Eigen::VectorXd& joints) {
  Pose p;
  const Eigen::Rotation2Dd r(base.z());
  double mass = robot.base.mass;
  Eigen::Vector2d moment = robot.base.mass * base.head<2>();
  int i = 0;
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector2d at = base.head<2>() + r * robot.arms[k].mount;
    double psi = base.z() + M_PI / 2;
    p.joints[k].push_back(at);
    for (const dynamics::Link& link : robot.arms[k].links) {
      psi += joints(i++);
      const Eigen::Vector2d e(std::cos(psi), std::sin(psi));
      moment += link.mass * (at + link.com * e);
      mass += link.mass;
      at += link.length * e;
      p.joints[k].push_back(at);
    }
    p.tip_angle[k] = psi;
  }
  p.centre_of_mass = moment / mass;
  return p;
}

struct SceneCase {
  const char* name;
  Scenario (*make)();
};

class ArmScenesTest : public ::testing::TestWithParam<SceneCase> {};

// End to end: the outcome (captured, except the two-link arms: docs/model-notes.md), the
// recorded tips where the links put them, the centre of mass of the whole system at rest,
// momentum conserved to round-off in the momentum formulation.
TEST_P(ArmScenesTest, EndsAsExpectedWithMomentumConserved) {
  const Scenario s = GetParam().make();
  std::cout << std::setprecision(10);
  ASSERT_EQ(s.Validate(), "");
  const RunResult r = Simulate(s);
  const bool two_links = s.model.robot.NumLinks(0) == 2;
  std::cout << s.name << ": " << ToString(r.outcome) << " t_c = " << r.capture_time << " s, end "
            << r.end_time << " s, impacts " << r.impacts[0] << " + " << r.impacts[1]
            << ", final spin " << r.final_target_spin / kDeg << " deg/s\n";
  if (two_links) {
    // Two joints per arm cannot give a tip velocity and hold the tip's angle: the least-
    // squares joint rates leave the tracking tip off the law (TrackingTipFollowsTheLaw...),
    // so the impacts damp the spin but the tips never close around the target.
    EXPECT_EQ(r.outcome, Outcome::kTimeout) << r.message;
    EXPECT_LT(std::abs(r.final_target_spin), 0.25 * s.initial.target_spin);
  } else {
    ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
    EXPECT_GT(r.capture_time, 10.0);
    EXPECT_LT(r.capture_time, 60.0);
    // Captured: the spin has been damped to a small fraction of its 10 deg/s.
    EXPECT_LT(std::abs(r.final_target_spin), 0.05 * s.initial.target_spin);
  }
  EXPECT_GE(r.impacts[0], 3);
  EXPECT_GE(r.impacts[1], 3);
  EXPECT_LT(r.momentum_drift_linear, 1e-10);
  EXPECT_LT(r.momentum_drift_angular, 1e-10);

  // Everything starts at rest but the target's spin, so the total linear momentum is zero
  // and the centre of mass of chaser and target must not move, while each body moves by
  // centimetres.
  const dynamics::Robot& robot = s.model.robot;
  const double m_c = robot.TotalMass(), m_t = s.model.target.mass;
  const auto system_centre = [&](const Sample& x) {
    const Pose p = Kinematics(robot, x.base, x.joints);
    return Eigen::Vector2d((m_c * p.centre_of_mass + m_t * x.target.head<2>()) / (m_c + m_t));
  };
  const Eigen::Vector2d centre0 = system_centre(r.samples.front());
  double target_travel = 0.0, centre_travel = 0.0, tip_error = 0.0;
  for (const Sample& x : r.samples) {
    const Pose p = Kinematics(robot, x.base, x.joints);
    for (int k = 0; k < 2; ++k)
      tip_error = std::max(tip_error, (p.joints[k].back() - x.tip[k]).norm());
    centre_travel = std::max(centre_travel, (system_centre(x) - centre0).norm());
    target_travel =
        std::max(target_travel, (x.target.head<2>() - r.samples.front().target.head<2>()).norm());
  }
  std::cout << "  system centre moved " << centre_travel << " m while the target moved "
            << target_travel << " m\n";
  EXPECT_LT(tip_error, 1e-12);
  EXPECT_GT(target_travel, 0.01);
  // Positions carry the integration error (rtol 1e-8): 1e-8 of the target's travel.
  EXPECT_LT(centre_travel, 1e-8 * target_travel);
}

// The full formulation integrates the base velocity instead of taking it from the momentum:
// its drift is integration error only, and the outcome is the same.
TEST_P(ArmScenesTest, FullFormulationConservesMomentumToTheTolerance) {
  const Scenario s = GetParam().make();
  std::cout << std::setprecision(10);
  SimulationOptions full;
  full.formulation = Formulation::kFull;
  full.record_samples = false;
  SimulationOptions momentum;
  momentum.record_samples = false;
  const RunResult f = Simulate(s, full);
  const RunResult m = Simulate(s, momentum);
  std::cout << s.name << ", full formulation: " << ToString(f.outcome)
            << " t_c = " << f.capture_time << " s (momentum formulation " << m.capture_time
            << " s), drift linear " << f.momentum_drift_linear << ", angular "
            << f.momentum_drift_angular << "\n";
  EXPECT_EQ(f.outcome, m.outcome);
  if (m.outcome == Outcome::kCaptured) {
    EXPECT_NEAR(f.capture_time, m.capture_time, 1e-3);
  }
  EXPECT_LT(f.momentum_drift_linear, 1e-5);
  EXPECT_LT(f.momentum_drift_angular, 1e-5);
}

// Relabelling: the mirror image has arm 1's table and angles on arm 2 and the other way
// round; physics does not know the labels, so the capture time is the same, and the file
// form of the mirror image (chaser.arm1_links and chaser.arm2_links swapped) too.
TEST_P(ArmScenesTest, SwappingTheArmsInTheMirrorImageChangesNothing) {
  const Scenario s = GetParam().make();
  std::cout << std::setprecision(10);
  SimulationOptions o;
  o.record_samples = false;
  const RunResult r = Simulate(s, o);
  const Scenario mirror = Mirrored(s);
  EXPECT_EQ(mirror.model.robot.NumLinks(0), s.model.robot.NumLinks(1));
  EXPECT_EQ(mirror.model.robot.NumLinks(1), s.model.robot.NumLinks(0));
  const RunResult m = Simulate(mirror, o);
  const Scenario from_file =
      ScenarioDocument::FromString(ScenarioDocument::FromScenario(mirror).ToToml(), "m.toml")
          .Build();
  const RunResult f = Simulate(from_file, o);
  std::cout << s.name << ", mirror image: " << ToString(m.outcome) << " t_c = " << m.capture_time
            << " s against " << r.capture_time << " s\n";
  EXPECT_EQ(m.outcome, r.outcome);
  EXPECT_EQ(f.outcome, r.outcome);
  EXPECT_EQ(m.impacts[0], r.impacts[1]);
  EXPECT_EQ(m.impacts[1], r.impacts[0]);
  if (r.outcome == Outcome::kCaptured) {
    EXPECT_NEAR(m.capture_time, r.capture_time, 1e-4);
    EXPECT_EQ(f.capture_time, m.capture_time);
  }
  EXPECT_NEAR(m.final_target_spin, -r.final_target_spin, 1e-4);
}

// The tracking law through the kinematics: in TRACK, with the chaser at rest (zero
// momentum, the generalised Jacobian's premise), the controller's joint rates move the
// joints, the base reacts so that momentum stays zero (H_b qd_b = -H_bm phi_dot), and the
// tips' velocities are the time derivative of the positions the links give (central
// differences of Kinematics() above). The tracking tip must then move with the law's
// velocity (MODEL.md 5.3, written out here), the other tip stand still, and both tips keep
// their angle.
TEST_P(ArmScenesTest, TrackingTipFollowsTheLawThroughTheKinematics) {
  const Scenario s = GetParam().make();
  std::cout << std::setprecision(10);
  const dynamics::Robot& robot = s.model.robot;
  const int n = robot.NumJoints();
  const StartGeometry g = InitialGeometry(s);
  const Eigen::Vector2d a = (g.tips[1] - g.tips[0]).normalized();  // the approach frame's x
  const bool redundant = robot.NumLinks(0) >= 3 && robot.NumLinks(1) >= 3;
  Eigen::VectorXd q = InitialStateVector(s).head(robot.Dof());
  dynamics::RobotData<double> data(robot);
  dynamics::ForwardKinematics(robot, q, Eigen::VectorXd::Zero(robot.Dof()), data);
  dynamics::ComputeMassMatrix(robot, data);
  const CaptureController controller(robot, s.model.target.radius, s.control, ApproachDirection(s));
  // A target drifting past the tips (towards -y, slightly towards +x).
  const Eigen::Vector2d v_t(0.004, -0.012);
  const double r_sum = s.model.target.radius + robot.arms[0].tip_radius;
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE("tracking arm " + std::to_string(k + 1));
    ControllerState state;
    state.phase = Phase::kTrack;
    state.tracking_arm = k;
    ControllerInput in;
    in.chaser = &data;
    in.target_position = g.target;
    in.target_velocity = v_t;
    ControllerWorkspace ws;
    Eigen::VectorXd phi_dot(n);
    controller.JointRates(state, in, ws, phi_dot);

    // The base's reaction under zero momentum.
    const Eigen::MatrixXd& H = data.mass_matrix;
    const Eigen::Vector3d base_rate =
        -H.topLeftCorner(3, 3).ldlt().solve(H.topRightCorner(3, n) * phi_dot);
    const double h = 1e-6;
    const auto pose = [&](double t) {
      const Eigen::Vector3d base = q.head<3>() + t * base_rate;
      return Kinematics(robot, base, q.tail(n) + t * phi_dot);
    };
    const Pose plus = pose(h), minus = pose(-h);
    std::array<Eigen::Vector2d, 2> v;
    std::array<double, 2> omega;
    for (int j = 0; j < 2; ++j) {
      v[j] = (plus.joints[j].back() - minus.joints[j].back()) / (2 * h);
      omega[j] = (plus.tip_angle[j] - minus.tip_angle[j]) / (2 * h);
    }

    // The law (MODEL.md 5.3), theta_p = 0 in the approach frame.
    const Eigen::Vector2d tip = g.tips[k];
    const double sigma = k == 0 ? -1.0 : 1.0;
    const Eigen::Vector2d x_p = g.target + sigma * r_sum * a;
    const Eigen::Vector2d u = v_t.normalized();
    const Eigen::Vector2d u_perp(-u.y(), u.x());
    const double cross = (x_p - tip).dot(u_perp);
    const double nu = cross >= 0 ? 1.0 : -1.0;
    const double th = s.control.theta_h;
    const Eigen::Vector2d d = -std::cos(th) * u + nu * std::sin(th) * u_perp;
    const double lambda = std::abs(cross) / std::sin(th);
    const Eigen::Vector2d confluence = tip + lambda * d;
    const double speed = std::min(
        s.control.v_max,
        s.control.k_h * lambda / std::max((confluence - x_p).norm(), s.control.eta) * v_t.norm());
    const Eigen::Vector2d law = speed * d;
    ASSERT_GT(speed, 1e-3);  // a real motion, not a standstill

    const double miss = (v[k] - law).norm() / speed;
    std::cout << s.name << ", arm " << k + 1 << " tracks: |v - v_law| / |v_law| = " << miss
              << ", other tip " << v[1 - k].norm() << " m/s, tip rates " << omega[0] << ", "
              << omega[1] << " rad/s\n";
    if (redundant) {
      EXPECT_LT(miss, 1e-3);
      EXPECT_LT(v[1 - k].norm(), 1e-3 * speed);
      EXPECT_LT(std::abs(omega[0]), 1e-3 * speed);
      EXPECT_LT(std::abs(omega[1]), 1e-3 * speed);
    } else {
      // Two joints per arm for three task components per tip: the damped least squares
      // trade the tip's velocity against its angle, and the tip misses the law by far.
      EXPECT_GT(miss, 0.1);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Arms, ArmScenesTest,
                         ::testing::Values(SceneCase{"TwoLinks", TwoLinkScene},
                                           SceneCase{"FourLinks", FourLinkScene},
                                           SceneCase{"FiveLinks", FiveLinkScene},
                                           SceneCase{"FourAndThreeLinks", AsymmetricFile}),
                         [](const ::testing::TestParamInfo<SceneCase>& info) {
                           return info.param.name;
                         });

}  // namespace
}  // namespace recap::planner
