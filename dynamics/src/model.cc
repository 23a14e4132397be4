#include "recap/dynamics/model.h"

#include <cmath>
#include <sstream>

#include "recap/common/units.h"
#include "recap/dynamics/paper_model.h"

namespace recap::dynamics {
namespace {

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }
bool NonNegativeFinite(double v) { return std::isfinite(v) && v >= 0.0; }

std::string Describe(const std::string& name, double value, const std::string& allowed) {
  std::ostringstream s;
  s << name << " = " << value << " is out of range: allowed " << allowed;
  return s.str();
}

}  // namespace

double Robot::TotalMass() const {
  double m = base.mass;
  for (const Arm& arm : arms)
    for (const Link& link : arm.links) m += link.mass;
  return m;
}

std::string Robot::Validate() const {
  if (!PositiveFinite(base.mass)) return Describe("base.mass", base.mass, "> 0");
  if (!PositiveFinite(base.inertia)) return Describe("base.inertia", base.inertia, "> 0");
  for (int k = 0; k < kNumArms; ++k) {
    const std::string arm = "arm" + std::to_string(k + 1);
    const int n = NumLinks(k);
    if (n < kMinLinksPerArm || n > kMaxLinksPerArm) {
      return arm + " has " + std::to_string(n) + " links: allowed " +
             std::to_string(kMinLinksPerArm) + " to " + std::to_string(kMaxLinksPerArm);
    }
    if (!std::isfinite(arms[k].mount.x()) || !std::isfinite(arms[k].mount.y()))
      return arm + ".mount is not finite";
    if (!PositiveFinite(arms[k].tip_radius))
      return Describe(arm + ".tip_radius", arms[k].tip_radius, "> 0");
    for (int j = 0; j < n; ++j) {
      const Link& l = arms[k].links[j];
      const std::string name = arm + ".link" + std::to_string(j + 1);
      if (!PositiveFinite(l.length)) return Describe(name + ".length", l.length, "> 0");
      if (!NonNegativeFinite(l.com) || l.com > l.length)
        return Describe(name + ".com", l.com, "0 <= com <= length");
      if (!PositiveFinite(l.mass)) return Describe(name + ".mass", l.mass, "> 0");
      if (!NonNegativeFinite(l.inertia)) return Describe(name + ".inertia", l.inertia, ">= 0");
    }
  }
  return "";
}

std::string Model::Validate() const {
  if (std::string e = robot.Validate(); !e.empty()) return e;
  if (!PositiveFinite(target.radius)) return Describe("target.radius", target.radius, "> 0");
  if (!PositiveFinite(target.mass)) return Describe("target.mass", target.mass, "> 0");
  if (!PositiveFinite(target.inertia)) return Describe("target.inertia", target.inertia, "> 0");
  if (!NonNegativeFinite(contact.stiffness) || contact.stiffness == 0.0)
    return Describe("contact.stiffness", contact.stiffness, "> 0");
  if (!NonNegativeFinite(contact.damping))
    return Describe("contact.damping", contact.damping, ">= 0");
  if (!NonNegativeFinite(contact.friction))
    return Describe("contact.friction", contact.friction, ">= 0");
  if (!PositiveFinite(contact.regularization))
    return Describe("contact.friction_regularization", contact.regularization, "> 0");
  if (contact.law == NormalLaw::kHuntCrossley) {
    if (!(std::isfinite(contact.exponent) && contact.exponent >= 1.0))
      return Describe("contact.exponent", contact.exponent, ">= 1");
    if (!NonNegativeFinite(contact.hc_damping))
      return Describe("contact.hc_damping", contact.hc_damping, ">= 0");
  }
  return "";
}

Robot Mirrored(const Robot& robot) {
  Robot m = robot;
  m.arms[0] = robot.arms[1];
  m.arms[1] = robot.arms[0];
  for (Arm& arm : m.arms) arm.mount.x() = -arm.mount.x();
  return m;
}

namespace {

Link UniformRod(double length, double mass) {
  return Link{length, length / 2.0, mass, mass * length * length / 12.0};
}

}  // namespace

Model PaperSimulationModel() {
  Model m;
  m.robot.base = Base{100.0, 16.7, Eigen::Vector2d(1.0, 1.0)};
  const std::vector<Link> links = {UniformRod(0.6, 24.0), UniformRod(0.5, 20.0),
                                   UniformRod(0.25, 12.0)};
  m.robot.arms[0] = Arm{Eigen::Vector2d(-0.5, 0.5), links, 0.1};
  m.robot.arms[1] = Arm{Eigen::Vector2d(0.5, 0.5), links, 0.1};
  m.target.radius = 0.35;
  m.target.mass = 50.0;
  m.target.inertia = 0.5 * 50.0 * 0.35 * 0.35;
  m.contact.law = NormalLaw::kSpringDamper;
  m.contact.stiffness = 900.0;
  m.contact.damping = 6.0;
  m.contact.friction = 0.1;
  m.contact.regularization = 1e-4;
  return m;
}

Model PaperExperimentModel() {
  // MODEL.md 7.2's calibrated test-bed values (the paper's Figure 12 table is not available).
  Model m;
  m.robot.base = Base{7.7, 0.0978, Eigen::Vector2d(0.32, 0.218)};
  const std::vector<Link> links = {Link{0.251, 0.251 / 2, 0.57, 1.78e-4},
                                   Link{0.181, 0.181 / 2, 0.57, 1.78e-4},
                                   Link{0.25, 0.25 / 2, 1.5, 1.5 * 0.25 * 0.25 / 12}};
  m.robot.arms[0] = Arm{Eigen::Vector2d(-0.16, 0.109), links, 0.01};
  m.robot.arms[1] = Arm{Eigen::Vector2d(0.16, 0.109), links, 0.01};
  m.target.radius = 0.13;
  m.target.mass = 2.0;
  m.target.inertia = 0.020;
  m.contact.law = NormalLaw::kSpringDamper;
  m.contact.stiffness = 2000.0;
  m.contact.damping = 5.0;
  m.contact.friction = 0.5;
  m.contact.regularization = 1e-4;
  return m;
}

namespace {
constexpr double kDeg = common::kDegToRad;
}

std::array<std::vector<double>, kNumArms> PaperSimulationJointAngles() {
  return {std::vector<double>{60 * kDeg, -90 * kDeg, -60 * kDeg},
          std::vector<double>{-60 * kDeg, 90 * kDeg, 60 * kDeg}};
}

std::array<std::vector<double>, kNumArms> PaperExperimentJointAngles() {
  return {std::vector<double>{60 * kDeg, -40 * kDeg, -110 * kDeg},
          std::vector<double>{-60 * kDeg, 40 * kDeg, 110 * kDeg}};
}

}  // namespace recap::dynamics
