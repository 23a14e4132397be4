// The constant description of the planar free-floating dual-arm chaser, the disc
// target and the contact between them (../shared/MODEL.md Sections 2 and 4).
//
// A Model is built once (from a scenario file or from code, see paper_model.h) and
// never changes during a run; everything an algorithm computes lives in a workspace
// (RobotData in kinematics.h). Model::Check() reports the first invalid value as a
// ModelProblem (which arm and link, the value's name, the allowed range), so callers can
// name it in their own terms (a scenario names its file key).
//
// Numbering: arm 0 is the paper's arm 1 (left), arm 1 the paper's arm 2 (right).
// Generalised coordinates q = [x0, y0, theta0, phi_arm0 (n0), phi_arm1 (n1)].
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace recap::dynamics {

inline constexpr int kNumArms = 2;

// The first invalid value of a model. `arm` and `link` are 0-based, -1 when the value is not
// an arm's or a link's. `name` is the value's name within its part: "length", "com", "mass",
// "inertia" for a link, "tip_radius" or "mount" for an arm ("" for its number of links),
// "base.mass", "target.radius", "contact.stiffness", ... otherwise. `message` follows the
// name: "= 0 is out of range: allowed > 0".
struct ModelProblem {
  int arm = -1;
  int link = -1;
  std::string name;
  std::string message;
  // The model's own terms: "arm1.link2.com = 0.6 is out of range: allowed 0 <= com <= length".
  std::string Text() const;
};
inline constexpr int kMinLinksPerArm = 1;
inline constexpr int kMaxLinksPerArm = 7;
inline constexpr int kBaseDof = 3;
inline constexpr int kMaxDof = kBaseDof + kNumArms * kMaxLinksPerArm;  // 17

struct Link {
  double length = 0.0;   // L_j, joint j to joint j+1 [m]
  double com = 0.0;      // c_j, proximal joint to centre of mass along the link [m]
  double mass = 0.0;     // m_j [kg]
  double inertia = 0.0;  // I_j about the centre of mass [kg m^2]
};

struct Arm {
  Eigen::Vector2d mount = Eigen::Vector2d::Zero();  // b_k, joint 1 in base coordinates [m]
  std::vector<Link> links;                           // proximal to distal
  double tip_radius = 0.0;                           // r_e of the spherical end-effector [m]
};

struct Base {
  double mass = 0.0;                              // m0 [kg]
  double inertia = 0.0;                           // I0 about its centre of mass [kg m^2]
  Eigen::Vector2d size = Eigen::Vector2d::Ones();  // outline for drawing (width, depth) [m]
};

struct Robot {
  Base base;
  std::array<Arm, kNumArms> arms;

  int NumLinks(int arm) const { return static_cast<int>(arms[arm].links.size()); }
  int NumJoints() const { return NumLinks(0) + NumLinks(1); }
  int Dof() const { return kBaseDof + NumJoints(); }
  // Index in q of joint 0 of `arm`.
  int JointOffset(int arm) const { return kBaseDof + (arm == 0 ? 0 : NumLinks(0)); }
  double TotalMass() const;
  std::optional<ModelProblem> Check() const;  // nullopt when valid
  std::string Validate() const;               // Check()'s text, "" when valid
};

// The disc target. Its mass, inertia and the contact parameters are what the
// controller never sees (planner/ only receives the radius).
template <typename Scalar>
struct TargetParams {
  Scalar radius = Scalar(0);   // r_t [m]
  Scalar mass = Scalar(0);     // m_t [kg]
  Scalar inertia = Scalar(0);  // I_t about its centre [kg m^2]
};
using Target = TargetParams<double>;

enum class NormalLaw {
  kSpringDamper,  // f_n = max(0, K delta + C delta_dot)           (MODEL.md 4, the paper's Eq. 6)
  kHuntCrossley,  // f_n = K delta^p max(0, 1 + d delta_dot)      (rigid-contact users' law)
};

template <typename Scalar>
struct ContactParams {
  NormalLaw law = NormalLaw::kSpringDamper;
  Scalar stiffness = Scalar(0);       // K_n [N/m] (Hunt-Crossley: [N/m^p])
  Scalar damping = Scalar(0);         // C_n [N s/m] (spring-damper only)
  Scalar friction = Scalar(0);        // mu [-]
  Scalar regularization = Scalar(1e-4);  // epsilon of sgn_eps [m/s]
  Scalar exponent = Scalar(1.5);      // p (Hunt-Crossley only)
  Scalar hc_damping = Scalar(0);      // d [s/m] (Hunt-Crossley only)
  // [s] 0: the law of MODEL.md 4, whose damping force jumps to C delta_dot at onset (the
  // simulator locates the onset as an event). > 0, for fixed-step integrators that cannot:
  // the damping rate is min(delta_dot, delta / damping_onset_time) while delta_dot > 0, so
  // the force rises continuously over the first damping_onset_time of a contact and a
  // stage that just crosses the onset sees an almost zero force instead of the full jump
  // (spring-damper only; see docs/estimation.md).
  double damping_onset_time = 0.0;
};
using Contact = ContactParams<double>;

struct Model {
  Robot robot;
  Target target;
  Contact contact;
  std::optional<ModelProblem> Check() const;  // nullopt when valid
  std::string Validate() const;               // Check()'s text, "" when valid
};

// Number of entries of the full state vector (StateLayout in system.h).
inline int StateSize(const Robot& robot) { return 2 * robot.Dof() + 6 + robot.NumJoints(); }

// Mirror image about the y axis (x -> -x): arm 0 and arm 1 swap, joint angles and
// mount x negate. Used by the mirror-symmetry tests and studies.
Robot Mirrored(const Robot& robot);

}  // namespace recap::dynamics
