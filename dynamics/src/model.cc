#include "recap/dynamics/model.h"

#include <cmath>
#include <sstream>
#include <utility>

#include "recap/common/units.h"
#include "recap/dynamics/paper_model.h"

namespace recap::dynamics {
namespace {

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }
bool NonNegativeFinite(double v) { return std::isfinite(v) && v >= 0.0; }

ModelProblem OutOfRange(int arm, int link, std::string name, double value,
                        const std::string& allowed) {
  std::ostringstream s;
  s << "= " << value << " is out of range: allowed " << allowed;
  return {arm, link, std::move(name), s.str()};
}
ModelProblem OutOfRange(std::string name, double value, const std::string& allowed) {
  return OutOfRange(-1, -1, std::move(name), value, allowed);
}

}  // namespace

double Robot::TotalMass() const {
  double m = base.mass;
  for (const Arm& arm : arms)
    for (const Link& link : arm.links) m += link.mass;
  return m;
}

std::string ModelProblem::Text() const {
  std::string where;
  if (arm >= 0) where = "arm" + std::to_string(arm + 1);
  if (link >= 0) where += ".link" + std::to_string(link + 1);
  if (!name.empty()) where += (where.empty() ? "" : ".") + name;
  return where + " " + message;
}

std::optional<ModelProblem> Robot::Check() const {
  if (!PositiveFinite(base.mass)) return OutOfRange("base.mass", base.mass, "> 0");
  if (!PositiveFinite(base.inertia)) return OutOfRange("base.inertia", base.inertia, "> 0");
  for (int k = 0; k < kNumArms; ++k) {
    const int n = NumLinks(k);
    if (n < kMinLinksPerArm || n > kMaxLinksPerArm) {
      return ModelProblem{k, -1, "",
                          "has " + std::to_string(n) + " links: allowed " +
                              std::to_string(kMinLinksPerArm) + " to " +
                              std::to_string(kMaxLinksPerArm)};
    }
    if (!std::isfinite(arms[k].mount.x()) || !std::isfinite(arms[k].mount.y()))
      return ModelProblem{k, -1, "mount", "is not finite"};
    if (!PositiveFinite(arms[k].tip_radius))
      return OutOfRange(k, -1, "tip_radius", arms[k].tip_radius, "> 0");
    for (int j = 0; j < n; ++j) {
      const Link& l = arms[k].links[j];
      if (!PositiveFinite(l.length)) return OutOfRange(k, j, "length", l.length, "> 0");
      if (!NonNegativeFinite(l.com) || l.com > l.length)
        return OutOfRange(k, j, "com", l.com, "0 <= com <= length");
      if (!PositiveFinite(l.mass)) return OutOfRange(k, j, "mass", l.mass, "> 0");
      if (!NonNegativeFinite(l.inertia)) return OutOfRange(k, j, "inertia", l.inertia, ">= 0");
    }
  }
  return std::nullopt;
}

std::string Robot::Validate() const {
  const std::optional<ModelProblem> p = Check();
  return p ? p->Text() : "";
}

std::optional<ModelProblem> Model::Check() const {
  if (std::optional<ModelProblem> p = robot.Check()) return p;
  if (!PositiveFinite(target.radius)) return OutOfRange("target.radius", target.radius, "> 0");
  if (!PositiveFinite(target.mass)) return OutOfRange("target.mass", target.mass, "> 0");
  if (!PositiveFinite(target.inertia)) return OutOfRange("target.inertia", target.inertia, "> 0");
  if (!NonNegativeFinite(contact.stiffness) || contact.stiffness == 0.0)
    return OutOfRange("contact.stiffness", contact.stiffness, "> 0");
  if (!NonNegativeFinite(contact.damping))
    return OutOfRange("contact.damping", contact.damping, ">= 0");
  if (!NonNegativeFinite(contact.friction))
    return OutOfRange("contact.friction", contact.friction, ">= 0");
  if (!PositiveFinite(contact.regularization))
    return OutOfRange("contact.friction_regularization", contact.regularization, "> 0");
  if (contact.law == NormalLaw::kHuntCrossley) {
    if (!(std::isfinite(contact.exponent) && contact.exponent >= 1.0))
      return OutOfRange("contact.exponent", contact.exponent, ">= 1");
    if (!NonNegativeFinite(contact.hc_damping))
      return OutOfRange("contact.hc_damping", contact.hc_damping, ">= 0");
  }
  return std::nullopt;
}

std::string Model::Validate() const {
  const std::optional<ModelProblem> p = Check();
  return p ? p->Text() : "";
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

// Both of the paper's chasers: two identical arms mounted symmetrically at (-x, y) and (x, y)
// of the base, and a spring-damper contact with the usual regularisation of friction.
Model SymmetricChaser(const Base& base, const std::vector<Link>& links,
                      const Eigen::Vector2d& right_mount, double tip_radius, const Target& target,
                      double stiffness, double damping, double friction) {
  Model m;
  m.robot.base = base;
  m.robot.arms[0] = Arm{Eigen::Vector2d(-right_mount.x(), right_mount.y()), links, tip_radius};
  m.robot.arms[1] = Arm{right_mount, links, tip_radius};
  m.target = target;
  m.contact.law = NormalLaw::kSpringDamper;
  m.contact.stiffness = stiffness;
  m.contact.damping = damping;
  m.contact.friction = friction;
  m.contact.regularization = 1e-4;
  return m;
}

}  // namespace

Model PaperSimulationModel() {
  const std::vector<Link> links = {UniformRod(0.6, 24.0), UniformRod(0.5, 20.0),
                                   UniformRod(0.25, 12.0)};
  return SymmetricChaser(Base{100.0, 16.7, Eigen::Vector2d(1.0, 1.0)}, links,
                         Eigen::Vector2d(0.5, 0.5), 0.1,
                         Target{0.35, 50.0, 0.5 * 50.0 * 0.35 * 0.35},
                         /*stiffness=*/900.0, /*damping=*/6.0, /*friction=*/0.1);
}

Model PaperExperimentModel() {
  // MODEL.md 7.2's calibrated test-bed values (the paper's Figure 12 table is not available).
  const std::vector<Link> links = {Link{0.251, 0.251 / 2, 0.57, 1.78e-4},
                                   Link{0.181, 0.181 / 2, 0.57, 1.78e-4}, UniformRod(0.25, 1.5)};
  return SymmetricChaser(Base{7.7, 0.0978, Eigen::Vector2d(0.32, 0.218)}, links,
                         Eigen::Vector2d(0.16, 0.109), 0.01, Target{0.13, 2.0, 0.020},
                         /*stiffness=*/2000.0, /*damping=*/5.0, /*friction=*/0.5);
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
