#include "recap/planner/scenario.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <utility>

#include "recap/common/units.h"
#include "recap/dynamics/kinematics.h"
#include "recap/dynamics/paper_model.h"
#include "schema.h"

namespace recap::planner {
namespace {

using common::kDegToRad;
using schema::kSharedLinks;
using schema::LinkFileKey;

// A model's problem in file terms: chaser.links.com[2] (arm 2) where both arms have the same
// array, chaser.arm2_links.com[2] where they differ; chaser.base_mass for base.mass.
ScenarioProblem InFileTerms(const Scenario& s, const dynamics::ModelProblem& p) {
  if (p.arm < 0) {
    const std::string key = p.name.rfind("base.", 0) == 0 ? "chaser.base_" + p.name.substr(5)
                                                           : p.name;
    return {key, key + " " + p.message};
  }
  if (p.link < 0) {
    if (p.name.empty()) {  // the number of links
      const std::string key = LinkFileKey(s, p.arm, "length");
      return {key, fmt::format("arm {} ({}) {}", p.arm + 1, key, p.message)};
    }
    const std::string key = "chaser." + p.name;  // one tip radius and one mount pair
    return {key, key + " " + p.message};
  }
  const std::string array = LinkFileKey(s, p.arm, p.name);
  const bool shared = array.rfind(kSharedLinks, 0) == 0;
  const std::string key = fmt::format("{}[{}]", array, p.link);
  return {key, fmt::format("{} {}{}", key, p.message,
                           shared ? fmt::format(" (arm {})", p.arm + 1) : std::string())};
}

std::string GeometryProblem(const Scenario& s) {
  const StartGeometry g = InitialGeometry(s);
  if (!(g.tip_distance > 1e-9)) {
    return "initial geometry: the two tips start at the same point, so the line the target "
           "starts on is undefined; change chaser.arm1_joints_deg or chaser.arm2_joints_deg";
  }
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    const double reach = s.model.target.radius + s.model.robot.arms[k].tip_radius;
    const double penetration = reach - (g.target - g.tips[k]).norm();
    if (penetration > 0.0) {
      const bool offset_pushes = k == 1 ? s.initial.target_offset > 0 : s.initial.target_offset < 0;
      const std::string advice =
          offset_pushes ? (k == 1 ? "reduce target.offset or move the arms"
                                  : "increase target.offset or move the arms")
                        : fmt::format(
                              "the tips are only {:.4g} m apart for a target reach of 2 x {:.4g} "
                              "m; open the arms (chaser.arm*_joints_deg) or use a smaller "
                              "target.radius",
                              g.tip_distance, reach);
      return fmt::format(
          "initial geometry: tip of arm {} starts inside the target "
          "(penetration {:.3g} m); {}",
          k + 1, penetration, advice);
    }
  }
  return "";
}

}  // namespace

StartGeometry InitialGeometry(const Scenario& s) {
  const dynamics::Robot& robot = s.model.robot;
  dynamics::VecN<double> q = dynamics::VecN<double>::Zero(robot.Dof());
  q.head<2>() = s.initial.base_position;
  q(2) = s.initial.base_angle;
  for (int k = 0; k < dynamics::kNumArms; ++k)
    for (int j = 0; j < robot.NumLinks(k); ++j)
      q(robot.JointOffset(k) + j) = s.initial.joint_angles[k][j];
  dynamics::RobotData<double> data(robot);
  dynamics::ForwardKinematics(robot, q, dynamics::VecN<double>::Zero(robot.Dof()), data);

  StartGeometry g;
  g.tips = data.tip_position;
  const Eigen::Vector2d along = g.tips[1] - g.tips[0];
  g.tip_distance = along.norm();
  const Eigen::Vector2d u =
      g.tip_distance > 0 ? Eigen::Vector2d(along / g.tip_distance) : Eigen::Vector2d::UnitX();
  g.target = 0.5 * (g.tips[0] + g.tips[1]) + s.initial.target_offset * u +
             s.initial.target_lateral * dynamics::Perp(u);
  return g;
}


integrators::IntegratorOptions EffectiveIntegratorOptions(const Scenario& s) {
  integrators::IntegratorOptions o = s.integrator;
  // The capture ODE's exact Jacobian costs some 30 right-hand sides and changes slowly
  // between the restarts at its discontinuities (each of which gets a fresh one): at most one
  // per 200 steps instead of CVODE's 51 took 5.9 % fewer instructions on paper-simulation,
  // 4.9 % at K_n = 1e5 N/m, 3.5 % at 1e6 and 1.1 % on paper-experiment, t_c within 2e-5 s
  // of CVODE's default (docs/performance-history.md).
  if (o.max_steps_between_jacobians == 0) o.max_steps_between_jacobians = 200;
  const auto& c = s.model.contact;
  if (s.contact_scaled_tolerances && c.law == dynamics::NormalLaw::kSpringDamper &&
      c.stiffness > kToleranceReferenceStiffness) {
    const double scale = std::pow(kToleranceReferenceStiffness / c.stiffness, 0.75);
    o.rtol *= scale;
    o.atol *= scale;
  }
  return o;
}

std::optional<ScenarioProblem> Scenario::Check() const {
  // Every key's own range first: these messages name the file key and its allowed range.
  if (std::optional<ScenarioProblem> p = schema::CheckSchemaRanges(*this)) return p;
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    const size_t n = model.robot.arms[k].links.size();
    if (initial.joint_angles[k].size() != n) {
      const std::string key = fmt::format("chaser.arm{}_joints_deg", k + 1);
      return ScenarioProblem{
          key, fmt::format("{} has {} entries but arm {} has {} links ({}): one angle per joint",
                           key, initial.joint_angles[k].size(), k + 1, n,
                           LinkFileKey(*this, k, "length"))};
    }
  }
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    const std::vector<dynamics::Link>& links = model.robot.arms[k].links;
    for (size_t j = 0; j < links.size(); ++j) {
      if (links[j].com > links[j].length) {
        const std::string key = fmt::format("{}[{}]", LinkFileKey(*this, k, "com"), j);
        return ScenarioProblem{
            key, fmt::format("{} = {} is out of range: allowed <= {}[{}] = {} [m]", key,
                             links[j].com, LinkFileKey(*this, k, "length"), j, links[j].length)};
      }
    }
  }
  // Damped least squares needs lambda_d > 0 where J_g J_g^T is singular everywhere.
  if (const int n = model.robot.NumJoints(); control.dls_damping == 0.0 && n < 6) {
    return ScenarioProblem{
        "control.dls_damping",
        fmt::format(
            "control.dls_damping = 0 is not allowed for a chaser with {} joints in all ({} + "
            "{}): the generalised Jacobian J_g is 6 x {}, so J_g J_g^T is singular and the "
            "damped least-squares inverse needs control.dls_damping > 0",
            n, model.robot.NumLinks(0), model.robot.NumLinks(1), n)};
  }
  if (std::optional<dynamics::ModelProblem> p = model.Check()) return InFileTerms(*this, *p);
  // The schema's ranges above cover every integrator key; this is the back-stop for options
  // set in code outside them (e.g. an unknown kind).
  if (std::string e = integrator.Validate(); !e.empty()) return ScenarioProblem{"", e};
  // Noise inside a continuously evaluated law would differ between integrator stages.
  if ((sensing.noise_position > 0 || sensing.noise_velocity > 0) && sensing.rate_hz == 0) {
    return ScenarioProblem{sensing.noise_position > 0 ? "control.noise_position"
                                                      : "control.noise_velocity",
                           "control.noise_position and control.noise_velocity need sampled "
                           "control: set control.rate_hz > 0"};
  }
  // The start geometry is set by the joint angles and the target's place; the offset is the
  // one value that moves the target alone.
  if (std::string e = GeometryProblem(*this); !e.empty())
    return ScenarioProblem{"target.offset", e};
  return std::nullopt;
}

std::string Scenario::Validate() const {
  const std::optional<ScenarioProblem> p = Check();
  return p ? p->message : "";
}

namespace {

// What tells the paper's two scenes apart (Section 4's simulation, Section 5's test bed),
// besides the chaser and its start joint angles. The rest is common: the target at rest on the
// chaser's axis spinning at 10 deg/s, theta_p = 0, 120 s.
struct PaperScene {
  double target_offset;   // [m]
  double theta_h_deg;     // [deg]
  double k_h;             // [-]
  double approach_speed;  // [m/s]
  double kp, kd;          // joint PD gains
  double tau_max;         // [N m]
  double rate_hz;         // 0: continuous control; the test bed's motion capture: 100 Hz
};

// clang-format off
//                                    offset theta_h k_h   approach kp     kd     tau_max rate_hz
constexpr PaperScene kPaperSimulation{0.02,  40.0,   10.0, 0.05,    500.0, 100.0, 50.0,   0.0};
constexpr PaperScene kPaperExperiment{0.01,  60.0,   6.0,  0.015,   120.0, 1.5,   5.0,    100.0};
// clang-format on

Scenario PaperScenario(std::string name, dynamics::Model model,
                       std::array<std::vector<double>, dynamics::kNumArms> joint_angles,
                       const PaperScene& p) {
  Scenario s;
  s.name = std::move(name);
  s.model = std::move(model);
  s.initial = InitialState{};
  s.initial.joint_angles = std::move(joint_angles);
  s.initial.target_offset = p.target_offset;
  s.initial.target_lateral = 0.0;
  s.initial.target_velocity = Eigen::Vector2d::Zero();
  s.initial.target_spin = 10 * kDegToRad;
  s.control = ControlParams{};
  s.control.theta_p = 0.0;
  s.control.theta_h = p.theta_h_deg * kDegToRad;
  s.control.k_h = p.k_h;
  s.control.approach_speed = p.approach_speed;
  s.control.kp = p.kp;
  s.control.kd = p.kd;
  s.control.tau_max = p.tau_max;
  s.sensing = SensingParams{};
  s.sensing.rate_hz = p.rate_hz;
  s.run.t_max = 120.0;
  return s;
}

}  // namespace

Scenario PaperSimulationScenario() {
  return PaperScenario("paper-simulation", dynamics::PaperSimulationModel(),
                       dynamics::PaperSimulationJointAngles(), kPaperSimulation);
}

Scenario PaperExperimentScenario() {
  return PaperScenario("paper-experiment", dynamics::PaperExperimentModel(),
                       dynamics::PaperExperimentJointAngles(), kPaperExperiment);
}

Scenario Mirrored(const Scenario& s) {
  Scenario m = s;
  m.model.robot = dynamics::Mirrored(s.model.robot);
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    m.initial.joint_angles[k] = s.initial.joint_angles[dynamics::kNumArms - 1 - k];
    for (double& phi : m.initial.joint_angles[k]) phi = -phi;
  }
  m.initial.base_angle = -s.initial.base_angle;
  m.initial.base_position.x() = -s.initial.base_position.x();
  // The tips' line keeps its direction (arm 1's tip is still on the left), so the target
  // that was nearer arm 2 is now nearer the new arm 1, and its lateral side is unchanged.
  m.initial.target_offset = -s.initial.target_offset;
  m.initial.target_velocity.x() = -s.initial.target_velocity.x();
  m.initial.target_spin = -s.initial.target_spin;
  m.initial.target_angle = -s.initial.target_angle;
  m.control.theta_p = -s.control.theta_p;
  return m;
}

}  // namespace recap::planner
