#include "recap/planner/scenario_io.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <tuple>
#include <utility>
#include <variant>
#include <vector>

#include "recap/dynamics/model.h"
#include "recap/integrators/integrator.h"

// How a document becomes a Scenario (Build):
//   1. walk the TOML tables: every key must be a schema key or a table that holds some;
//   2. for each schema key take the document's value or the default, and check its type,
//      finiteness, range and array length;
//   3. cross-key checks of the schema (every chaser.links array has one entry per link);
//   4. throw every problem found so far at once, in file order;
//   5. fill a Scenario through the schema's setters (degrees -> radians), then let
//      Scenario::Validate() check what needs the whole scenario (joint counts, centres of
//      mass within their links, the start geometry); its message starts with the file key,
//      which locates it in the file.
// Source positions are recorded at parse time, and values set by Set/SetNumber remember
// that, so every message says where the offending value came from.

namespace recap::planner {
namespace {

constexpr double kDeg = M_PI / 180.0;

// ---------------------------------------------------------------------------------------
// The schema: one entry per key. Everything else in this file is driven by it.

enum class Kind { kNumber, kInteger, kBool, kString, kEnum, kNumberArray };

// A resolved value in file units (degrees for *_deg keys).
// Absent: a per-arm links key that is not given (the arm takes the shared chaser.links
// value), or a shared chaser.links key that both arms give for themselves.
using Absent = std::monostate;
using Value = std::variant<Absent, bool, std::int64_t, double, std::string, std::vector<double>>;
bool IsAbsent(const Value& v) { return std::holds_alternative<Absent>(v); }

struct Bound {
  double value;
  bool exclusive;
};
constexpr Bound Gt(double v) { return {v, true}; }
constexpr Bound Ge(double v) { return {v, false}; }
constexpr Bound Lt(double v) { return {v, true}; }
constexpr Bound Le(double v) { return {v, false}; }

// Size of a kNumberArray key: exactly 2 ([x, y]-like), or one entry per link.
constexpr int kPair = 2;
constexpr int kPerLink = -1;

// Reads and writes one key of a Scenario in Scenario units (radians).
struct Access {
  std::function<void(Scenario&, const Value&)> set;
  std::function<Value(const Scenario&)> get;
};

struct KeySpec {
  std::string key;
  Kind kind = Kind::kNumber;
  std::string unit;  // "" when dimensionless
  bool required = false;
  std::optional<Value> fallback;  // the default, unless required
  std::optional<Bound> min;
  std::optional<Bound> max;
  std::string description;
  int size = 0;                      // kNumberArray only
  std::vector<std::string> choices;  // kEnum only
  double scale = 1.0;                // Scenario value = file value * scale
  // Per-arm links keys (chaser.arm1_links.mass): optional, no default; when not given the
  // arm has the value of this shared key (chaser.links.mass).
  std::string inherits;
  Access access;
};

// Accessors from a generic lambda `[](auto& s) -> auto& { return s.field; }`, which works
// for Scenario& and const Scenario& alike.
template <typename Ref>
Access DoubleField(Ref ref) {
  return {[ref](Scenario& s, const Value& v) { ref(s) = std::get<double>(v); },
          [ref](const Scenario& s) { return Value(ref(s)); }};
}
template <typename Ref>
Access BoolField(Ref ref) {
  return {[ref](Scenario& s, const Value& v) { ref(s) = std::get<bool>(v); },
          [ref](const Scenario& s) { return Value(ref(s)); }};
}
template <typename Ref>
Access IntegerField(Ref ref) {
  return {[ref](Scenario& s, const Value& v) {
            using T = std::remove_reference_t<decltype(ref(s))>;
            ref(s) = static_cast<T>(std::get<std::int64_t>(v));
          },
          [ref](const Scenario& s) { return Value(static_cast<std::int64_t>(ref(s))); }};
}
template <typename Ref>
Access Vector2Field(Ref ref) {
  return {[ref](Scenario& s, const Value& v) {
            const auto& a = std::get<std::vector<double>>(v);
            ref(s) = Eigen::Vector2d(a[0], a[1]);
          },
          [ref](const Scenario& s) {
            const Eigen::Vector2d& p = ref(s);
            return Value(std::vector<double>{p.x(), p.y()});
          }};
}
template <typename Ref>
Access VectorField(Ref ref) {
  return {[ref](Scenario& s, const Value& v) { ref(s) = std::get<std::vector<double>>(v); },
          [ref](const Scenario& s) { return Value(ref(s)); }};
}
// Link fields: in a file, one chaser.links table for both arms, or chaser.arm1_links and
// chaser.arm2_links where the arms differ. The file form of a Scenario is canonical per
// field: the shared key when both arms have the same array, else both per-arm keys.
bool SameLinkField(const Scenario& s, double dynamics::Link::*field) {
  const std::vector<dynamics::Link>& a = s.model.robot.arms[0].links;
  const std::vector<dynamics::Link>& b = s.model.robot.arms[1].links;
  if (a.size() != b.size()) return false;
  for (size_t j = 0; j < a.size(); ++j)
    if (a[j].*field != b[j].*field) return false;
  return true;
}
std::vector<double> LinkValues(const Scenario& s, int arm, double dynamics::Link::*field) {
  std::vector<double> a;
  for (const dynamics::Link& link : s.model.robot.arms[arm].links) a.push_back(link.*field);
  return a;
}
void SetLinkValues(Scenario& s, int arm, double dynamics::Link::*field,
                   const std::vector<double>& a) {
  std::vector<dynamics::Link>& links = s.model.robot.arms[arm].links;
  links.resize(a.size());
  for (size_t j = 0; j < a.size(); ++j) links[j].*field = a[j];
}
// chaser.links.<field>: both arms.
Access SharedLinkField(double dynamics::Link::*field) {
  return {[field](Scenario& s, const Value& v) {
            if (IsAbsent(v)) return;
            for (int k = 0; k < dynamics::kNumArms; ++k)
              SetLinkValues(s, k, field, std::get<std::vector<double>>(v));
          },
          [field](const Scenario& s) {
            return SameLinkField(s, field) ? Value(LinkValues(s, 0, field)) : Value(Absent{});
          }};
}
// chaser.arm<k+1>_links.<field>: arm k only.
Access ArmLinkField(int arm, double dynamics::Link::*field) {
  return {[arm, field](Scenario& s, const Value& v) {
            if (!IsAbsent(v)) SetLinkValues(s, arm, field, std::get<std::vector<double>>(v));
          },
          [arm, field](const Scenario& s) {
            return SameLinkField(s, field) ? Value(Absent{}) : Value(LinkValues(s, arm, field));
          }};
}

constexpr std::array<const char*, 4> kLinkFields = {"length", "com", "mass", "inertia"};
double dynamics::Link::*LinkMember(std::string_view leaf) {
  if (leaf == "length") return &dynamics::Link::length;
  if (leaf == "com") return &dynamics::Link::com;
  if (leaf == "mass") return &dynamics::Link::mass;
  return &dynamics::Link::inertia;
}
const std::string kSharedLinks = "chaser.links.";

std::string ArmLinksKey(int arm, std::string_view leaf) {
  return fmt::format("chaser.arm{}_links.{}", arm + 1, leaf);
}
bool IsSharedLinksKey(std::string_view key) { return key.rfind(kSharedLinks, 0) == 0; }

Value Num(double v) { return Value(v); }
Value Int(std::int64_t v) { return Value(v); }
Value Flag(bool v) { return Value(v); }
Value Str(const char* v) { return Value(std::string(v)); }
Value Arr(std::vector<double> v) { return Value(std::move(v)); }

const char* LawName(dynamics::NormalLaw law) {
  switch (law) {
    case dynamics::NormalLaw::kSpringDamper:
      return "spring-damper";
    case dynamics::NormalLaw::kHuntCrossley:
      return "hunt-crossley";
  }
  return "unknown";
}

// GCC 12 warns about every member a designated initializer leaves at its default, which is
// the point of writing the table this way.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
std::vector<KeySpec> MakeSchema() {
  using dynamics::Link;
  // Entries of one TOML table must be contiguous (ToToml writes one [table] header each).
  std::vector<KeySpec> s = {
      {.key = "scenario.name",
       .kind = Kind::kString,
       .fallback = Str("scenario"),
       .description = "name of the scenario, used in reports and output file names",
       .access = {[](Scenario& sc, const Value& v) { sc.name = std::get<std::string>(v); },
                  [](const Scenario& sc) { return Value(sc.name); }}},

      // --- chaser (MODEL.md 2)
      {.key = "chaser.base_mass",
       .unit = "kg",
       .required = true,
       .min = Gt(0),
       .description = "mass m0 of the base",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.robot.base.mass; })},
      {.key = "chaser.base_inertia",
       .unit = "kg m^2",
       .required = true,
       .min = Gt(0),
       .description = "moment of inertia I0 of the base about its centre of mass",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.robot.base.inertia; })},
      {.key = "chaser.base_size",
       .kind = Kind::kNumberArray,
       .unit = "m",
       .fallback = Arr({1.0, 1.0}),
       .min = Gt(0),
       .description = "[width, depth] of the base outline; used for drawing only",
       .size = kPair,
       .access = Vector2Field([](auto& sc) -> auto& { return sc.model.robot.base.size; })},
      {.key = "chaser.base_position",
       .kind = Kind::kNumberArray,
       .unit = "m",
       .fallback = Arr({0.0, 0.0}),
       .description = "[x0, y0]: initial position of the base's centre of mass",
       .size = kPair,
       .access = Vector2Field([](auto& sc) -> auto& { return sc.initial.base_position; })},
      {.key = "chaser.base_attitude_deg",
       .unit = "deg",
       .fallback = Num(0.0),
       .min = Ge(-180),
       .max = Le(180),
       .description = "initial attitude theta0 of the base; at 0 the base faces +y",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.initial.base_angle; })},
      {.key = "chaser.mount",
       .kind = Kind::kNumberArray,
       .unit = "m",
       .required = true,
       .description = "[s, h]: joint 1 of arm 1 (left) sits at (-s, h), of arm 2 (right) at "
                      "(+s, h) in base coordinates",
       .size = kPair,
       .access = {[](Scenario& sc, const Value& v) {
                    const auto& a = std::get<std::vector<double>>(v);
                    sc.model.robot.arms[0].mount = Eigen::Vector2d(-a[0], a[1]);
                    sc.model.robot.arms[1].mount = Eigen::Vector2d(a[0], a[1]);
                  },
                  [](const Scenario& sc) {
                    const Eigen::Vector2d& b = sc.model.robot.arms[1].mount;
                    return Value(std::vector<double>{b.x(), b.y()});
                  }}},
      {.key = "chaser.tip_radius",
       .unit = "m",
       .required = true,
       .min = Gt(0),
       .description = "radius r_e of the spherical end-effectors (the tips)",
       .access = {[](Scenario& sc, const Value& v) {
                    for (dynamics::Arm& arm : sc.model.robot.arms)
                      arm.tip_radius = std::get<double>(v);
                  },
                  [](const Scenario& sc) { return Value(sc.model.robot.arms[0].tip_radius); }}},
      {.key = "chaser.arm1_joints_deg",
       .kind = Kind::kNumberArray,
       .unit = "deg",
       .required = true,
       .min = Ge(-180),
       .max = Le(180),
       .description = "initial joint angles phi_1 of arm 1 (left), proximal joint first; one "
                      "per link",
       .size = kPerLink,
       .scale = kDeg,
       .access = VectorField([](auto& sc) -> auto& { return sc.initial.joint_angles[0]; })},
      {.key = "chaser.arm2_joints_deg",
       .kind = Kind::kNumberArray,
       .unit = "deg",
       .required = true,
       .min = Ge(-180),
       .max = Le(180),
       .description = "initial joint angles phi_2 of arm 2 (right), proximal joint first; one "
                      "per link",
       .size = kPerLink,
       .scale = kDeg,
       .access = VectorField([](auto& sc) -> auto& { return sc.initial.joint_angles[1]; })},
      {.key = "chaser.links.length",
       .kind = Kind::kNumberArray,
       .unit = "m",
       .required = true,
       .min = Gt(0),
       .description = "link lengths L_j, proximal first, of both arms (required unless "
                      "chaser.arm1_links and chaser.arm2_links both give them)",
       .size = kPerLink,
       .access = SharedLinkField(&Link::length)},
      {.key = "chaser.links.com",
       .kind = Kind::kNumberArray,
       .unit = "m",
       .required = true,
       .min = Ge(0),
       .description = "distance c_j from each link's proximal joint to its centre of mass "
                      "(at most L_j)",
       .size = kPerLink,
       .access = SharedLinkField(&Link::com)},
      {.key = "chaser.links.mass",
       .kind = Kind::kNumberArray,
       .unit = "kg",
       .required = true,
       .min = Gt(0),
       .description = "link masses m_j; the last link's includes the end-effector",
       .size = kPerLink,
       .access = SharedLinkField(&Link::mass)},
      {.key = "chaser.links.inertia",
       .kind = Kind::kNumberArray,
       .unit = "kg m^2",
       .required = true,
       .min = Ge(0),
       .description = "link moments of inertia I_j about their centres of mass",
       .size = kPerLink,
       .access = SharedLinkField(&Link::inertia)},
      {.key = "chaser.servo.kp",
       .unit = "N m/rad",
       .fallback = Num(500.0),
       .min = Gt(0),
       .description = "joint servo stiffness K_p (MODEL.md 5.5)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.kp; })},
      {.key = "chaser.servo.kd",
       .unit = "N m s/rad",
       .fallback = Num(100.0),
       .min = Ge(0),
       .description = "joint servo damping K_d",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.kd; })},
      {.key = "chaser.servo.tau_max",
       .unit = "N m",
       .fallback = Num(50.0),
       .min = Gt(0),
       .description = "joint torque limit: the servo torque is clipped to +-tau_max",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.tau_max; })},

      // --- target (MODEL.md 2)
      {.key = "target.mass",
       .unit = "kg",
       .required = true,
       .min = Gt(0),
       .description = "mass m_t of the disc (never seen by the controller)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.target.mass; })},
      {.key = "target.inertia",
       .unit = "kg m^2",
       .required = true,
       .min = Gt(0),
       .description = "moment of inertia I_t about the disc's centre (a uniform disc: m_t "
                      "r_t^2 / 2)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.target.inertia; })},
      {.key = "target.radius",
       .unit = "m",
       .required = true,
       .min = Gt(0),
       .description = "radius r_t of the disc (the one target property the controller knows)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.target.radius; })},
      {.key = "target.spin_deg_s",
       .unit = "deg/s",
       .fallback = Num(10.0),
       .description = "initial spin omega_t0, counter-clockwise positive",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.initial.target_spin; })},
      {.key = "target.offset",
       .unit = "m",
       .fallback = Num(0.02),
       .description = "start on the line through the two tip centres, this far from their "
                      "midpoint towards arm 2 (negative: towards arm 1)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.initial.target_offset; })},
      {.key = "target.lateral_offset",
       .unit = "m",
       .fallback = Num(0.0),
       .description = "start offset perpendicular to the tips' line (towards +y when arm 2's "
                      "tip is on the +x side)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.initial.target_lateral; })},
      {.key = "target.velocity",
       .kind = Kind::kNumberArray,
       .unit = "m/s",
       .fallback = Arr({0.0, 0.0}),
       .description = "[vx, vy]: initial velocity v_t of the disc's centre",
       .size = kPair,
       .access = Vector2Field([](auto& sc) -> auto& { return sc.initial.target_velocity; })},
      {.key = "target.attitude_deg",
       .unit = "deg",
       .fallback = Num(0.0),
       .description = "initial attitude theta_t of the disc",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.initial.target_angle; })},

      // --- contact (MODEL.md 4)
      {.key = "contact.model",
       .kind = Kind::kEnum,
       .fallback = Str("spring-damper"),
       .description = "normal force law: spring-damper f_n = max(0, K delta + C delta_dot) "
                      "(the paper's Eq. 6) or hunt-crossley f_n = K delta^p max(0, 1 + d "
                      "delta_dot)",
       .choices = {"spring-damper", "hunt-crossley"},
       .access = {
           [](Scenario& sc, const Value& v) {
             sc.model.contact.law = std::get<std::string>(v) == "hunt-crossley"
                                        ? dynamics::NormalLaw::kHuntCrossley
                                        : dynamics::NormalLaw::kSpringDamper;
           },
           [](const Scenario& sc) { return Value(std::string(LawName(sc.model.contact.law))); }}},
      {.key = "contact.stiffness",
       .unit = "N/m",
       .required = true,
       .min = Gt(0),
       .description = "contact stiffness K_n (hunt-crossley: in N/m^p)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.stiffness; })},
      {.key = "contact.damping",
       .unit = "N s/m",
       .required = true,
       .min = Ge(0),
       .description = "contact damping C_n (spring-damper only)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.damping; })},
      {.key = "contact.friction",
       .required = true,
       .min = Ge(0),
       .description = "Coulomb friction coefficient mu between tip and disc",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.friction; })},
      {.key = "contact.friction_regularization",
       .unit = "m/s",
       .fallback = Num(1e-4),
       .min = Gt(0),
       .description = "epsilon of the regularised sign sgn(v) = v / sqrt(v^2 + epsilon^2); "
                      "epsilon -> 0 is Coulomb's law",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.regularization; })},
      {.key = "contact.exponent",
       .fallback = Num(1.5),
       .min = Ge(1),
       .description = "exponent p of the hunt-crossley law",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.exponent; })},
      {.key = "contact.hc_damping",
       .unit = "s/m",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "damping d of the hunt-crossley law",
       .access = DoubleField([](auto& sc) -> auto& { return sc.model.contact.hc_damping; })},

      // --- control (MODEL.md 5)
      {.key = "control.theta_p_deg",
       .unit = "deg",
       .fallback = Num(0.0),
       .min = Ge(-90),
       .max = Le(90),
       .description = "contact angle theta_p of the aim point (the mirror image has -theta_p)",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.theta_p; })},
      {.key = "control.theta_h_deg",
       .unit = "deg",
       .fallback = Num(40.0),
       .min = Gt(0),
       .max = Le(90),
       .description = "angle theta_h of the hand path to the predicted target path",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.theta_h; })},
      {.key = "control.k_h",
       .fallback = Num(10.0),
       .min = Ge(1),
       .description = "speed gain k_h of the tracking law (Eq. 14); >= 1 reaches the "
                      "confluence point first",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.k_h; })},
      {.key = "control.approach_speed",
       .unit = "m/s",
       .fallback = Num(0.05),
       .min = Gt(0),
       .description = "tip speed during APPROACH (both tips towards each other) and of rule 8",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.approach_speed; })},
      {.key = "control.v_max",
       .unit = "m/s",
       .fallback = Num(0.2),
       .min = Gt(0),
       .description = "clamp of the commanded tip speed",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.v_max; })},
      {.key = "control.v_min",
       .unit = "m/s",
       .fallback = Num(1e-3),
       .min = Gt(0),
       .description = "below this target speed no path is predicted and rule 8 closes the gap",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.v_min; })},
      {.key = "control.eta",
       .unit = "m",
       .fallback = Num(1e-3),
       .min = Gt(0),
       .description = "floor eta of the distances divided by in Eq. 14 and rule 8",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.eta; })},
      {.key = "control.dls_damping",
       .fallback = Num(1e-3),
       .min = Ge(0),
       .description = "lambda_d of the damped least-squares inverse of J_g; 0 only with 6 "
                      "or more joints in all (below that J_g J_g^T is always singular)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.dls_damping; })},
      {.key = "control.delta_on",
       .unit = "m",
       .fallback = Num(1e-6),
       .min = Ge(0),
       .description = "penetration at which the controller sees a contact begin (hysteresis)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.delta_on; })},
      {.key = "control.momentum_compensation",
       .kind = Kind::kBool,
       .fallback = Flag(false),
       .description = "subtract the measured chaser momentum in Eq. 17 (not in the paper)",
       .access = BoolField([](auto& sc) -> auto& { return sc.control.momentum_compensation; })},
      {.key = "control.approach_through_first_contact",
       .kind = Kind::kBool,
       .fallback = Flag(false),
       .description = "APPROACH lasts until the first contact ends (MODEL.md 5.2 option)",
       .access =
           BoolField([](auto& sc) -> auto& { return sc.control.approach_through_first_contact; })},
      {.key = "control.rate_hz",
       .unit = "Hz",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "sampling rate f_c of the controller with zero-order hold; 0: "
                      "continuous control",
       .access = DoubleField([](auto& sc) -> auto& { return sc.sensing.rate_hz; })},
      {.key = "control.delay",
       .unit = "s",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "delay of the target measurements",
       .access = DoubleField([](auto& sc) -> auto& { return sc.sensing.delay; })},
      {.key = "control.noise_position",
       .unit = "m",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "sigma_p of Gaussian noise on the measured target position (needs "
                      "rate_hz > 0)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.sensing.noise_position; })},
      {.key = "control.noise_velocity",
       .unit = "m/s",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "sigma_v of Gaussian noise on the measured target velocity (needs "
                      "rate_hz > 0)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.sensing.noise_velocity; })},
      {.key = "control.noise_seed",
       .kind = Kind::kInteger,
       .fallback = Int(1),
       .min = Ge(0),
       .description = "seed of the measurement noise generator",
       .access = IntegerField([](auto& sc) -> auto& { return sc.sensing.seed; })},

      // --- outcome (MODEL.md 6)
      {.key = "capture.v_tol",
       .unit = "m/s",
       .fallback = Num(1e-3),
       .min = Gt(0),
       .description = "CAPTURED needs abs(delta_dot) and abs(v_s) below this at both contacts",
       .access = DoubleField([](auto& sc) -> auto& { return sc.capture.v_tol; })},
      {.key = "capture.dwell",
       .unit = "s",
       .fallback = Num(1.0),
       .min = Gt(0),
       .description = "T_dwell: how long the capture condition must hold without a break",
       .access = DoubleField([](auto& sc) -> auto& { return sc.capture.dwell; })},
      {.key = "capture.escape_radius",
       .unit = "m",
       .fallback = Num(3.0),
       .min = Gt(0),
       .description = "ESCAPED when the target centre is further than this from the base",
       .access = DoubleField([](auto& sc) -> auto& { return sc.capture.escape_radius; })},
      {.key = "capture.singular_tol",
       .fallback = Num(1e-6),
       .min = Ge(0),
       .description = "FAULT when the smallest singular value of J_g falls below this",
       .access = DoubleField([](auto& sc) -> auto& { return sc.capture.singular_tol; })},
      {.key = "capture.chatter_events",
       .kind = Kind::kInteger,
       .fallback = Int(50),
       .min = Ge(1),
       .max = Le(1e6),
       .description = "FAULT (contact chattering) when more than this many contact events "
                      "happen ...",
       .access = IntegerField([](auto& sc) -> auto& { return sc.capture.chatter_events; })},
      {.key = "capture.chatter_window",
       .unit = "s",
       .fallback = Num(0.05),
       .min = Gt(0),
       .description = "... within this time window",
       .access = DoubleField([](auto& sc) -> auto& { return sc.capture.chatter_window; })},

      // --- run
      {.key = "run.t_max",
       .unit = "s",
       .fallback = Num(120.0),
       .min = Gt(0),
       .description = "TIMEOUT after this much simulated time",
       .access = DoubleField([](auto& sc) -> auto& { return sc.run.t_max; })},
      {.key = "run.output_rate",
       .unit = "1/s",
       .fallback = Num(50.0),
       .min = Gt(0),
       .description = "time-series samples per second (events add samples)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.run.output_rate; })},

      // --- integrator (integrators/include/recap/integrators/integrator.h)
      {.key = "integrator.name",
       .kind = Kind::kEnum,
       .fallback = Str("cvode"),
       .description = "cvode: BDF, stiff (the default); arkode-erk: explicit Runge-Kutta; "
                      "rk4: fixed-step reference",
       .choices = {"cvode", "arkode-erk", "rk4"},
       .access = {
           [](Scenario& sc, const Value& v) {
             sc.integrator.kind = integrators::ParseIntegratorKind(std::get<std::string>(v));
           },
           [](const Scenario& sc) { return Value(integrators::ToString(sc.integrator.kind)); }}},
      {.key = "integrator.rtol",
       .fallback = Num(1e-8),
       .min = Gt(0),
       .max = Lt(1),
       .description = "relative tolerance",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.rtol; })},
      {.key = "integrator.atol",
       .fallback = Num(1e-10),
       .min = Gt(0),
       .description = "absolute tolerance (in the units of each state entry)",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.atol; })},
      {.key = "integrator.contact_scaled_tolerances",
       .kind = Kind::kBool,
       .fallback = Flag(true),
       .description = "multiply rtol and atol by sqrt(1000 N/m / K_n) for a spring-damper "
                      "contact stiffer than 1000 N/m, so that t_c stays within 1e-3 s of "
                      "converged up to K_n = 1e7 N/m (docs/integrators.md); false: use them as "
                      "given",
       .access = BoolField([](auto& sc) -> auto& { return sc.contact_scaled_tolerances; })},
      {.key = "integrator.max_step",
       .unit = "s",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "largest step; 0: no limit",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.max_step; })},
      {.key = "integrator.max_order",
       .kind = Kind::kInteger,
       .fallback = Int(5),
       .min = Ge(1),
       .max = Le(5),
       .description = "largest BDF order of cvode",
       .access = IntegerField([](auto& sc) -> auto& { return sc.integrator.max_order; })},
      {.key = "integrator.initial_step",
       .unit = "s",
       .fallback = Num(0.0),
       .min = Ge(0),
       .description = "first step; 0: chosen by the integrator",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.initial_step; })},
      {.key = "integrator.max_steps",
       .kind = Kind::kInteger,
       .fallback = Int(1000000),
       .min = Ge(1),
       .description = "steps allowed per output interval before the run ends as FAULT",
       .access = IntegerField([](auto& sc) -> auto& { return sc.integrator.max_steps; })},
      {.key = "integrator.rk4_step",
       .unit = "s",
       .fallback = Num(1e-3),
       .min = Gt(0),
       .description = "fixed step of rk4",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.rk4_step; })},
      {.key = "integrator.event_tolerance",
       .unit = "s",
       .fallback = Num(1e-12),
       .min = Gt(0),
       .description = "rk4 locates events to within this time",
       .access = DoubleField([](auto& sc) -> auto& { return sc.integrator.event_tolerance; })},
  };
  // chaser.arm1_links and chaser.arm2_links: the shared links keys again, one arm each.
  const auto shared_end =
      std::find_if(s.begin(), s.end(), [](const KeySpec& k) { return IsSharedLinksKey(k.key); }) +
      kLinkFields.size();
  std::vector<KeySpec> per_arm;
  for (int arm = 0; arm < dynamics::kNumArms; ++arm) {
    for (auto it = shared_end - kLinkFields.size(); it != shared_end; ++it) {
      KeySpec k = *it;
      const std::string leaf = k.key.substr(kSharedLinks.size());
      k.inherits = k.key;
      k.key = ArmLinksKey(arm, leaf);
      k.required = false;
      k.description = fmt::format("arm {} ({}) only: overrides {} for this arm", arm + 1,
                                  arm == 0 ? "left" : "right", k.inherits);
      k.access = ArmLinkField(arm, LinkMember(leaf));
      per_arm.push_back(std::move(k));
    }
  }
  s.insert(shared_end, per_arm.begin(), per_arm.end());
  // Invariants of the table itself (a programming error here aborts, it is not user input).
  std::set<std::string> tables_done;
  std::string table;
  for (const KeySpec& spec : s) {
    const std::string t = spec.key.substr(0, spec.key.rfind('.'));
    // Descriptions go into Markdown table cells, where '|' would end the cell.
    const bool optional = !spec.inherits.empty() && !spec.required && !spec.fallback;
    const bool ok = (optional || spec.required != spec.fallback.has_value()) && spec.access.set &&
                    spec.description.find('|') == std::string::npos && spec.access.get &&
                    (t == table || tables_done.insert(t).second);
    if (!ok) {
      std::fprintf(stderr, "recap: scenario schema entry '%s' is inconsistent\n", spec.key.c_str());
      std::abort();
    }
    table = t;
  }
  return s;
}
#pragma GCC diagnostic pop

const std::vector<KeySpec>& Schema() {
  static const std::vector<KeySpec> schema = MakeSchema();
  return schema;
}

// Index of a key of the schema (a programming error if there is none).
size_t SchemaIndex(std::string_view key) {
  for (size_t i = 0; i < Schema().size(); ++i)
    if (Schema()[i].key == key) return i;
  std::fprintf(stderr, "recap: no scenario schema key '%.*s'\n", static_cast<int>(key.size()),
               key.data());
  std::abort();
}

const KeySpec* FindSpec(std::string_view key) {
  for (const KeySpec& spec : Schema())
    if (spec.key == key) return &spec;
  return nullptr;
}

// "chaser" and "chaser.links" for "chaser.links.mass", etc.
const std::set<std::string>& TableNames() {
  static const std::set<std::string> names = [] {
    std::set<std::string> n;
    for (const KeySpec& spec : Schema())
      for (size_t dot = spec.key.find('.'); dot != std::string::npos;
           dot = spec.key.find('.', dot + 1))
        n.insert(spec.key.substr(0, dot));
    return n;
  }();
  return names;
}

// ---------------------------------------------------------------------------------------
// Text helpers.

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string Nearest(std::string_view word, const std::vector<std::string>& candidates,
                    size_t max_distance) {
  std::string best;
  size_t best_distance = max_distance + 1;
  for (const std::string& c : candidates) {
    const size_t d = EditDistance(word, c);
    if (d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

std::string LastSegment(std::string_view key) {
  const size_t dot = key.rfind('.');
  return std::string(dot == std::string_view::npos ? key : key.substr(dot + 1));
}

// " (did you mean 'target.mass'?)" or "".
std::string KeySuggestion(const std::string& name) {
  std::vector<std::string> keys;
  for (const KeySpec& spec : Schema()) keys.push_back(spec.key);
  std::vector<std::string> all = keys;
  all.insert(all.end(), TableNames().begin(), TableNames().end());
  const auto quote = [](const std::string& k) { return " (did you mean '" + k + "'?)"; };
  // A typo: target.mas for target.mass.
  if (std::string k = Nearest(name, all, 1); !k.empty()) return quote(k);
  // The right name in the wrong table (control.kp for chaser.servo.kp) beats a near miss in
  // the right table (control.k_h).
  const std::string leaf = LastSegment(name);
  std::vector<std::string> same_leaf;
  for (const std::string& k : keys)
    if (LastSegment(k) == leaf) same_leaf.push_back(k);
  if (same_leaf.size() == 1) return quote(same_leaf[0]);
  // A forgotten unit suffix: control.theta_h for control.theta_h_deg.
  for (const std::string& k : keys)
    if (k.rfind(name + "_", 0) == 0) return quote(k);
  if (std::string k = Nearest(name, all, std::max<size_t>(2, name.size() / 4)); !k.empty())
    return quote(k);
  return "";
}

// Shortest text that reads back as the same double ("0.1", "-50", "1e-8").
std::string NumberText(double v) {
  std::string t = fmt::format("{}", v);
  // fmt writes "1e-08"; the exponent's leading zeros carry nothing.
  if (const size_t e = t.find('e'); e != std::string::npos) {
    size_t digits = e + 1;
    if (digits < t.size() && (t[digits] == '-' || t[digits] == '+')) ++digits;
    while (digits + 1 < t.size() && t[digits] == '0') t.erase(digits, 1);
  }
  return t;
}

// TOML needs a '.' or an exponent to make a float; "1" would read back as an integer.
std::string TomlFloat(double v) {
  std::string t = NumberText(v);
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}

std::string QuotedText(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          out += fmt::format("\\u{:04X}", static_cast<unsigned char>(c));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// How a value is written in a TOML file (and in messages and the docs).
std::string ValueText(const Value& value) {
  struct Visitor {
    std::string operator()(Absent) const { return ""; }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return fmt::format("{}", i); }
    std::string operator()(double d) const { return TomlFloat(d); }
    std::string operator()(const std::string& s) const { return QuotedText(s); }
    std::string operator()(const std::vector<double>& a) const {
      std::string out = "[";
      for (size_t i = 0; i < a.size(); ++i) {
        if (i) out += ", ";
        out += TomlFloat(a[i]);
      }
      return out + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

// A user's value as written (numbers in shortest form), for messages.
std::string NodeText(const toml::node& node) {
  if (const auto* i = node.as_integer()) return fmt::format("{}", i->get());
  if (const auto* f = node.as_floating_point()) return NumberText(f->get());
  if (const auto* b = node.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* s = node.as_string()) return QuotedText(s->get());
  if (const auto* a = node.as_array()) {
    std::string out = "[";
    for (size_t i = 0; i < a->size(); ++i) {
      if (i) out += ", ";
      out += NodeText(*a->get(i));
    }
    return out + "]";
  }
  if (node.is_table()) return "{...}";
  std::ostringstream os;  // dates and times
  node.visit([&os](const auto& n) { os << n; });
  return os.str();
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date or time";
  }
}

std::string UnitSuffix(const KeySpec& spec) {
  return spec.unit.empty() ? "" : " [" + spec.unit + "]";
}

std::string RangeText(const KeySpec& spec) {
  const auto side = [](const Bound& b, const char* strict, const char* loose) {
    return fmt::format("{} {}", b.exclusive ? strict : loose, NumberText(b.value));
  };
  if (spec.min && spec.max)
    return side(*spec.min, ">", ">=") + " and " + side(*spec.max, "<", "<=");
  if (spec.min) return side(*spec.min, ">", ">=");
  if (spec.max) return side(*spec.max, "<", "<=");
  return "any finite value";
}

std::string ChoicesText(const KeySpec& spec) {
  std::string out;
  for (size_t i = 0; i < spec.choices.size(); ++i) {
    if (i) out += ", ";
    out += QuotedText(spec.choices[i]);
  }
  return out;
}

std::string ExpectedText(const KeySpec& spec) {
  switch (spec.kind) {
    case Kind::kNumber:
      return "a number" + UnitSuffix(spec);
    case Kind::kInteger:
      return "an integer";
    case Kind::kBool:
      return "true or false";
    case Kind::kString:
      return "a string in quotes";
    case Kind::kEnum:
      return "one of " + ChoicesText(spec);
    case Kind::kNumberArray:
      return (spec.size == kPair
                  ? std::string("an array of 2 numbers")
                  : fmt::format("an array of {} to {} numbers, one per link",
                                dynamics::kMinLinksPerArm, dynamics::kMaxLinksPerArm)) +
             UnitSuffix(spec);
  }
  return "";
}

// A value of a Scenario (scale: its unit factor) back in file units, as short as exact.
double FileUnits(double internal, double scale) {
  if (scale == 1.0) return internal;
  const double plain = internal / scale;
  for (int digits = 12; digits <= 17; ++digits) {
    const std::string text = fmt::format("{:.{}g}", plain, digits);
    double candidate = 0.0;
    std::from_chars(text.data(), text.data() + text.size(), candidate);
    if (candidate * scale == internal) return candidate;
  }
  return plain;
}

// "" when `internal` (= file value * scale) is finite and within the key's bounds; else the
// message in file units. Scaled values get a few ulps of slack, so that a Scenario written
// in code with M_PI / 2 passes a bound of 90 degrees.
std::string NumberProblem(const KeySpec& spec, const std::string& key, double internal,
                          double scale) {
  const double shown = FileUnits(internal, scale);
  if (!std::isfinite(internal))
    return fmt::format("{} = {} is not a finite number", key, NumberText(shown));
  const auto below = [&](const Bound& b) {
    const double bound = b.value * scale;
    const double slack = scale == 1.0 ? 0.0 : 1e-12 * std::abs(bound);
    return b.exclusive ? !(internal > bound) : !(internal >= bound - slack);
  };
  const auto above = [&](const Bound& b) {
    const double bound = b.value * scale;
    const double slack = scale == 1.0 ? 0.0 : 1e-12 * std::abs(bound);
    return b.exclusive ? !(internal < bound) : !(internal <= bound + slack);
  };
  if ((spec.min && below(*spec.min)) || (spec.max && above(*spec.max))) {
    return fmt::format("{} = {} is out of range: allowed {}{}", key, NumberText(shown),
                       RangeText(spec), UnitSuffix(spec));
  }
  return "";
}

std::string StringProblem(const KeySpec& spec, const std::string& key, const std::string& s) {
  if (spec.kind == Kind::kEnum) {
    if (std::find(spec.choices.begin(), spec.choices.end(), s) != spec.choices.end()) return "";
    std::string hint;
    if (std::string n = Nearest(s, spec.choices, 3); !n.empty())
      hint = " (did you mean " + QuotedText(n) + "?)";
    return fmt::format("{} = {} is not allowed: expected one of {}{}", key, QuotedText(s),
                       ChoicesText(spec), hint);
  }
  if (s.empty()) return key + " is empty: expected a non-empty string";
  for (const char c : s)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return key + " = " + QuotedText(s) + " contains a control character";
  return "";
}

std::string SizeProblem(const KeySpec& spec, const std::string& key, size_t n,
                        const std::string& text) {
  const bool ok = spec.size == kPair ? n == 2
                                     : n >= static_cast<size_t>(dynamics::kMinLinksPerArm) &&
                                           n <= static_cast<size_t>(dynamics::kMaxLinksPerArm);
  if (ok) return "";
  return fmt::format("{} = {} has {} entries: expected {}", key, text, n, ExpectedText(spec));
}

// A key with an optional element index: "chaser.links.mass[2]".
struct KeyRef {
  std::string base;
  int index = -1;
  bool ok = true;
  std::string Display() const { return index < 0 ? base : fmt::format("{}[{}]", base, index); }
};

KeyRef ParseKeyRef(std::string_view text) {
  KeyRef ref;
  const size_t open = text.find('[');
  if (open == std::string_view::npos) {
    ref.base = std::string(text);
    return ref;
  }
  ref.base = std::string(text.substr(0, open));
  const std::string_view digits = text.substr(open + 1, text.size() - open - 2);
  int index = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  ref.ok = text.back() == ']' && !digits.empty() && ec == std::errc() &&
           end == digits.data() + digits.size() && index >= 0;
  ref.index = index;
  return ref;
}

std::string Trim(std::string_view s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

bool IsPlainKey(std::string_view k) {
  return !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::vector<std::string> SplitKey(const std::string& key) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', start)) {
    parts.push_back(key.substr(start, dot - start));
    start = dot + 1;
  }
  parts.push_back(key.substr(start));
  return parts;
}

}  // namespace

// ---------------------------------------------------------------------------------------

InputError::InputError(std::string message, std::string source, int line, int column,
                       std::string key)
    : std::runtime_error(std::move(message)),
      source_(std::move(source)),
      line_(line),
      column_(column),
      key_(std::move(key)) {}

namespace internal {

struct DocumentData {
  struct Position {
    int key_line = 0, key_column = 0;
    int value_line = 0, value_column = 0;
  };
  toml::table root;
  std::string source;
  // Keyed by "a.b.c" and "a.b.c[i]". Kept apart from the table because toml++ drops source
  // positions when a node is copied, and documents are copied.
  std::map<std::string, Position> positions;
  // Values set by Set/SetNumber: key (or "key[i]") -> where it came from.
  struct Override {
    std::string source;  // "--set" or "SetNumber"
    std::string text;    // "--set target.mass=50"
  };
  std::map<std::string, Override> overrides;

  void RecordPositions(const toml::table& table, const std::string& prefix) {
    for (auto&& [k, node] : table) {
      const std::string name = prefix + std::string(k.str());
      positions[name] = {
          static_cast<int>(k.source().begin.line), static_cast<int>(k.source().begin.column),
          static_cast<int>(node.source().begin.line), static_cast<int>(node.source().begin.column)};
      if (const toml::table* t = node.as_table()) RecordPositions(*t, name + ".");
      if (const toml::array* a = node.as_array()) {
        for (size_t i = 0; i < a->size(); ++i) {
          const toml::source_region& r = a->get(i)->source();
          positions[fmt::format("{}[{}]", name, i)] = {
              static_cast<int>(r.begin.line), static_cast<int>(r.begin.column),
              static_cast<int>(r.begin.line), static_cast<int>(r.begin.column)};
        }
      }
    }
  }

  const toml::node* Find(const std::string& key) const {
    const toml::table* table = &root;
    const std::vector<std::string> parts = SplitKey(key);
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      const toml::node* n = table->get(parts[i]);
      if (!n || !n->is_table()) return nullptr;
      table = n->as_table();
    }
    return table->get(parts.back());
  }

  // The table that holds `key`, created as needed.
  toml::table& Parent(const std::string& key, const std::string& source) {
    toml::table* table = &root;
    const std::vector<std::string> parts = SplitKey(key);
    std::string prefix;
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      if (i) prefix += ".";
      prefix += parts[i];
      toml::node* n = table->get(parts[i]);
      if (!n) n = &table->insert_or_assign(parts[i], toml::table{}).first->second;
      if (!n->is_table()) {
        throw InputError(fmt::format("{}: {} is not a table in {}, so {} cannot be set", source,
                                     prefix, this->source, key),
                         source, 0, 0, key);
      }
      table = n->as_table();
    }
    return *table;
  }
};

}  // namespace internal

namespace {

using Impl = internal::DocumentData;

struct Problem {
  std::string key;
  std::string message;
  std::string source;
  int line = 0;
  int column = 0;
  std::string via;  // the override that set the value, if any

  std::string Text() const {
    if (!via.empty()) return via + ": " + message;
    if (line > 0) return fmt::format("{}:{}:{}: {}", source, line, column, message);
    return source + ": " + message;
  }
  // File positions first (in file order), then overrides, then missing keys.
  int Rank() const { return !via.empty() ? 1 : line > 0 ? 0 : 2; }
};

// Checks a document against the schema, collecting every problem.
class Resolver {
 public:
  explicit Resolver(const Impl& doc) : doc_(doc) {}

  // Where the value of `key` (maybe "key[i]") came from.
  Problem At(const std::string& key, const std::string& message, bool key_position = false) const {
    Problem p{key, message, doc_.source, 0, 0, ""};
    const KeyRef ref = ParseKeyRef(key);
    for (const std::string& k : {key, ref.base}) {
      if (auto o = doc_.overrides.find(k); o != doc_.overrides.end()) {
        p.source = o->second.source;
        p.via = o->second.text;
        return p;
      }
    }
    for (const std::string& k : {key, ref.base}) {
      if (auto pos = doc_.positions.find(k); pos != doc_.positions.end()) {
        p.line = key_position ? pos->second.key_line : pos->second.value_line;
        p.column = key_position ? pos->second.key_column : pos->second.value_column;
        return p;
      }
    }
    // A per-arm links value that is not given came from the shared key.
    if (const KeySpec* spec = FindSpec(ref.base); spec && !spec->inherits.empty()) {
      const KeyRef shared{spec->inherits, ref.index, true};
      Problem q = At(shared.Display(), message, key_position);
      q.key = key;
      return q;
    }
    return p;
  }

  void Add(Problem p) { problems_.push_back(std::move(p)); }

  // Unknown keys and sections that are not tables.
  void CheckStructure() { Walk(doc_.root, ""); }

  // The value of `spec` in file units: the document's, else the default. nullopt when the
  // value is missing (a problem if `report_missing`) or has a problem.
  std::optional<Value> Resolve(const KeySpec& spec, bool report_missing) {
    const toml::node* node = doc_.Find(spec.key);
    if (!node) {
      if (spec.fallback) return spec.fallback;
      if (!spec.inherits.empty()) return Value(Absent{});
      const bool shared_links = IsSharedLinksKey(spec.key);
      const std::string leaf = LastSegment(spec.key);
      if (shared_links && doc_.Find(ArmLinksKey(0, leaf)) && doc_.Find(ArmLinksKey(1, leaf)))
        return Value(Absent{});
      if (report_missing) {
        const std::string alternative =
            shared_links ? fmt::format(", or give both {} and {}", ArmLinksKey(0, leaf),
                                       ArmLinksKey(1, leaf))
                         : "";
        Add(At(spec.key, fmt::format("missing required key '{}' ({}{}){}", spec.key,
                                     spec.description, UnitSuffix(spec), alternative)));
      }
      return std::nullopt;
    }
    return Parse(spec, spec.key, *node);
  }

  // Every links array of an arm (its own chaser.arm<k>_links key where given, else the
  // shared chaser.links key) has one entry per link of that arm.
  void CheckLinkArrays(const std::vector<std::optional<Value>>& values) {
    std::set<std::string> reported;
    for (int arm = 0; arm < dynamics::kNumArms; ++arm) {
      // The key that gives arm `arm` its `leaf` array, and the array; null when unknown.
      const auto effective = [&](const std::string& leaf) -> std::pair<std::string, const Value*> {
        for (const std::string& key : {ArmLinksKey(arm, leaf), kSharedLinks + leaf}) {
          const std::optional<Value>& v = values[SchemaIndex(key)];
          if (!v) return {key, nullptr};
          if (!IsAbsent(*v)) return {key, &*v};
        }
        return {"", nullptr};
      };
      const auto [reference, lengths] = effective("length");
      if (!lengths) continue;
      const size_t n = std::get<std::vector<double>>(*lengths).size();
      for (const char* leaf : kLinkFields) {
        const auto [key, v] = effective(leaf);
        if (!v) continue;
        const size_t m = std::get<std::vector<double>>(*v).size();
        if (m == n || !reported.insert(key).second) continue;
        const std::string rule =
            IsSharedLinksKey(key) && IsSharedLinksKey(reference)
                ? std::string("every chaser.links array has one entry per link")
                : fmt::format(
                      "every links array of arm {} ({} where given, else {}) has one "
                      "entry per link",
                      arm + 1, ArmLinksKey(arm, "*"), kSharedLinks + "*");
        Add(At(key,
               fmt::format("{} has {} entries but {} has {}: {}", key, m, reference, n, rule)));
      }
    }
  }

  // A shared links key that both arms override is refused when nothing would use it: when
  // it was set by an override (a sample that would change nothing), or when the per-arm
  // keys are the file's own (a dead value). Overriding both arms from the command line
  // over a file's shared table is fine.
  void CheckUnusedSharedLinks() {
    // The override ("key" or "key[i]") that set `key`, or "".
    const auto override_of = [&](const std::string& key) {
      for (const auto& [k, o] : doc_.overrides)
        if (ParseKeyRef(k).base == key) return k;
      return std::string();
    };
    const auto overridden = [&](const std::string& key) { return !override_of(key).empty(); };
    for (const char* leaf : kLinkFields) {
      const std::string shared = kSharedLinks + leaf;
      const std::string arm1 = ArmLinksKey(0, leaf);
      const std::string arm2 = ArmLinksKey(1, leaf);
      if (!doc_.Find(shared) || !doc_.Find(arm1) || !doc_.Find(arm2)) continue;
      if (overridden(shared) || !(overridden(arm1) || overridden(arm2))) {
        const std::string set_by = override_of(shared);
        Add(At(set_by.empty() ? shared : set_by,
               fmt::format("{} has no effect: both arms have their own ({} and {}); "
                           "remove it or set those",
                           shared, arm1, arm2)));
      }
    }
  }

  // Throws the problems as one InputError: the first (in file order) gives source, line,
  // column and key; the message lists them all.
  void ThrowIfAny() {
    if (problems_.empty()) return;
    std::stable_sort(problems_.begin(), problems_.end(), [](const Problem& a, const Problem& b) {
      return std::make_tuple(a.Rank(), a.line, a.column) <
             std::make_tuple(b.Rank(), b.line, b.column);
    });
    std::string message;
    // Appended piecewise: GCC 12 reports a false -Wrestrict for "literal" + std::string&&.
    for (const Problem& p : problems_) {
      if (!message.empty()) message += '\n';
      message += p.Text();
    }
    const Problem& first = problems_.front();
    throw InputError(message, first.source, first.line, first.column, first.key);
  }

 private:
  void Walk(const toml::table& table, const std::string& prefix) {
    for (auto&& [k, node] : table) {
      const std::string name = prefix + std::string(k.str());
      const bool plain = IsPlainKey(k.str());
      if (plain && FindSpec(name)) continue;
      if (plain && TableNames().count(name)) {
        if (const toml::table* t = node.as_table()) {
          Walk(*t, name + ".");
        } else {
          Add(At(name,
                 fmt::format("{} must be a table ([{}] or {}.key = ...), not {}", name, name, name,
                             TypeName(node)),
                 true));
        }
        continue;
      }
      // Descend into unknown tables so the message names a whole key ('targt.mass').
      if (const toml::table* t = node.as_table(); t && plain && !t->empty()) {
        Walk(*t, name + ".");
        continue;
      }
      const std::string shown = plain ? name : prefix + QuotedText(k.str());
      Add(At(name, fmt::format("unknown key '{}'{}", shown, KeySuggestion(name)), true));
    }
  }

  // `element`: the node is one entry of the key's array, so a number is expected.
  std::optional<Value> TypeProblem(const KeySpec& spec, const std::string& key,
                                   const toml::node& node, bool element = false) {
    const std::string expected = element ? "a number" + UnitSuffix(spec) : ExpectedText(spec);
    if (node.is_table()) {
      Add(At(key, fmt::format("{} is a table: expected {}", key, expected)));
    } else {
      Add(At(key, fmt::format("{} = {} is {}: expected {}", key, NodeText(node), TypeName(node),
                              expected)));
    }
    return std::nullopt;
  }

  // A problem message (if any) becomes a Problem; true when there was none.
  bool Accept(const std::string& key, const std::string& message) {
    if (message.empty()) return true;
    Add(At(key, message));
    return false;
  }

  std::optional<double> ParseDouble(const KeySpec& spec, const std::string& key,
                                    const toml::node& node, bool element = false) {
    if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
    if (const auto* f = node.as_floating_point()) return f->get();
    TypeProblem(spec, key, node, element);
    return std::nullopt;
  }

  std::optional<Value> Parse(const KeySpec& spec, const std::string& key, const toml::node& node) {
    switch (spec.kind) {
      case Kind::kNumber: {
        const std::optional<double> v = ParseDouble(spec, key, node);
        if (!v || !Accept(key, NumberProblem(spec, key, *v, 1.0))) return std::nullopt;
        return Value(*v);
      }
      case Kind::kInteger: {
        std::int64_t v = 0;
        if (const auto* i = node.as_integer()) {
          v = i->get();
        } else if (const auto* f = node.as_floating_point()) {
          const double d = f->get();
          // 2^63 is exact as a double; anything at or beyond it does not fit.
          if (!(std::isfinite(d) && d == std::floor(d) && std::abs(d) < 0x1p63)) {
            Add(At(key, fmt::format("{} = {} must be an integer", key, NumberText(d))));
            return std::nullopt;
          }
          v = static_cast<std::int64_t>(d);
        } else {
          return TypeProblem(spec, key, node);
        }
        if (!Accept(key, NumberProblem(spec, key, static_cast<double>(v), 1.0)))
          return std::nullopt;
        return Value(v);
      }
      case Kind::kBool:
        if (const auto* b = node.as_boolean()) return Value(b->get());
        return TypeProblem(spec, key, node);
      case Kind::kString:
      case Kind::kEnum: {
        const auto* s = node.as_string();
        if (!s) return TypeProblem(spec, key, node);
        if (!Accept(key, StringProblem(spec, key, s->get()))) return std::nullopt;
        return Value(s->get());
      }
      case Kind::kNumberArray: {
        const toml::array* a = node.as_array();
        if (!a) return TypeProblem(spec, key, node);
        if (!Accept(key, SizeProblem(spec, key, a->size(), NodeText(node)))) return std::nullopt;
        std::vector<double> values;
        bool ok = true;
        for (size_t i = 0; i < a->size(); ++i) {
          const std::string element = fmt::format("{}[{}]", key, i);
          const std::optional<double> v = ParseDouble(spec, element, *a->get(i), true);
          ok = v && Accept(element, NumberProblem(spec, element, *v, 1.0)) && ok;
          values.push_back(v.value_or(0.0));
        }
        if (!ok) return std::nullopt;
        return Value(values);
      }
    }
    return std::nullopt;
  }

  const Impl& doc_;
  std::vector<Problem> problems_;
};

// Every key of the document in schema order, in file units; throws InputError on problems.
std::vector<Value> ResolveAll(const Impl& doc) {
  Resolver r(doc);
  r.CheckStructure();
  std::vector<std::optional<Value>> values;
  for (const KeySpec& spec : Schema()) values.push_back(r.Resolve(spec, true));
  r.CheckLinkArrays(values);
  r.CheckUnusedSharedLinks();
  r.ThrowIfAny();
  std::vector<Value> out;
  for (std::optional<Value>& v : values) out.push_back(std::move(*v));
  // The canonical form of the links, as FromScenario writes it: per field, the shared key
  // when both arms have the same array, else each arm's own.
  for (const char* leaf : kLinkFields) {
    Value& shared = out[SchemaIndex(kSharedLinks + leaf)];
    Value& arm1 = out[SchemaIndex(ArmLinksKey(0, leaf))];
    Value& arm2 = out[SchemaIndex(ArmLinksKey(1, leaf))];
    if (IsAbsent(arm1)) arm1 = shared;
    if (IsAbsent(arm2)) arm2 = shared;
    if (arm1 == arm2) {
      shared = std::move(arm1);
      arm1 = arm2 = Absent{};
    } else {
      shared = Absent{};
    }
  }
  return out;
}

Value ToScenarioUnits(const KeySpec& spec, Value v) {
  if (spec.scale == 1.0) return v;
  if (auto* d = std::get_if<double>(&v)) *d *= spec.scale;
  if (auto* a = std::get_if<std::vector<double>>(&v))
    for (double& x : *a) x *= spec.scale;
  return v;
}

Value ToFileUnits(const KeySpec& spec, Value v) {
  if (spec.scale == 1.0) return v;
  if (auto* d = std::get_if<double>(&v)) *d = FileUnits(*d, spec.scale);
  if (auto* a = std::get_if<std::vector<double>>(&v))
    for (double& x : *a) x = FileUnits(x, spec.scale);
  return v;
}

void InsertValue(toml::table& table, const std::string& leaf, const Value& value) {
  struct Visitor {
    toml::table& t;
    const std::string& k;
    void operator()(Absent) const {}
    void operator()(bool b) const { t.insert_or_assign(k, b); }
    void operator()(std::int64_t i) const { t.insert_or_assign(k, i); }
    void operator()(double d) const { t.insert_or_assign(k, d); }
    void operator()(const std::string& s) const { t.insert_or_assign(k, s); }
    void operator()(const std::vector<double>& a) const {
      toml::array arr;
      for (double x : a) arr.push_back(x);
      t.insert_or_assign(k, std::move(arr));
    }
  };
  std::visit(Visitor{table, leaf}, value);
}

nlohmann::json JsonValue(const Value& value) {
  struct Visitor {
    nlohmann::json operator()(Absent) const { return nullptr; }
    nlohmann::json operator()(bool b) const { return b; }
    nlohmann::json operator()(std::int64_t i) const { return i; }
    nlohmann::json operator()(double d) const { return d; }
    nlohmann::json operator()(const std::string& s) const { return s; }
    nlohmann::json operator()(const std::vector<double>& a) const { return a; }
  };
  return std::visit(Visitor{}, value);
}

bool IsNumericSpec(const KeySpec& spec, const KeyRef& ref) {
  return ref.index < 0 ? spec.kind == Kind::kNumber || spec.kind == Kind::kInteger
                       : spec.kind == Kind::kNumberArray;
}

std::string KindName(const KeySpec& spec) {
  switch (spec.kind) {
    case Kind::kNumber:
      return "number";
    case Kind::kInteger:
      return "integer";
    case Kind::kBool:
      return "bool";
    case Kind::kString:
    case Kind::kEnum:
      return "string";
    case Kind::kNumberArray:
      return spec.size == kPair ? "number[2]" : "number[links]";
  }
  return "";
}

// The spec for `ref`, or an InputError naming the nearest key (from `source`).
const KeySpec& SpecOrThrow(const KeyRef& ref, const std::string& shown, const std::string& source,
                           const std::string& via) {
  if (!ref.ok) {
    throw InputError(fmt::format("{}: '{}' is not a key: expected name or name[index]", via, shown),
                     source, 0, 0, shown);
  }
  const KeySpec* spec = FindSpec(ref.base);
  if (!spec && TableNames().count(ref.base)) {
    std::string keys;
    for (const KeySpec& k : Schema()) {
      if (k.key.rfind(ref.base + ".", 0) != 0) continue;
      if (!keys.empty()) keys += ", ";
      keys += k.key;
    }
    throw InputError(
        fmt::format("{}: {} is a table, not a key: set one of {}", via, ref.base, keys), source, 0,
        0, ref.base);
  }
  if (!spec) {
    throw InputError(fmt::format("{}: unknown key '{}'{}", via, ref.base, KeySuggestion(ref.base)),
                     source, 0, 0, ref.base);
  }
  return *spec;
}

void ThrowNotNumeric(const KeySpec& spec, const KeyRef& ref, const std::string& source,
                     const std::string& via) {
  std::string hint;
  if (spec.kind == Kind::kNumberArray) {
    hint = fmt::format(": it is an array, use {}[i]", ref.base);
  } else if (ref.index >= 0 && (spec.kind == Kind::kNumber || spec.kind == Kind::kInteger)) {
    hint = fmt::format(": it is not an array, use {}", ref.base);
  } else {
    hint = fmt::format(": it is a {}", KindName(spec));
  }
  throw InputError(fmt::format("{}: {} is not a numeric key{}", via, ref.Display(), hint), source,
                   0, 0, ref.Display());
}

// Element `ref.index` of the array `spec` in `doc` (the default array if the key is unset),
// replaced by `value`. `element_source` names the value in messages.
void SetElement(Impl& doc, const KeySpec& spec, const KeyRef& ref, toml::node&& value,
                const std::string& source, const std::string& via) {
  toml::table& parent = doc.Parent(spec.key, source);
  const std::string leaf = LastSegment(spec.key);
  toml::node* node = parent.get(leaf);
  if (!node) {
    // An arm's own links array starts as a copy of the shared one.
    const toml::node* shared = spec.inherits.empty() ? nullptr : doc.Find(spec.inherits);
    if (shared && shared->is_array()) {
      parent.insert_or_assign(leaf, *shared->as_array());
    } else if (spec.fallback) {
      InsertValue(parent, leaf, *spec.fallback);
    } else if (IsSharedLinksKey(spec.key) && doc.Find(ArmLinksKey(0, leaf)) &&
               doc.Find(ArmLinksKey(1, leaf))) {
      throw InputError(fmt::format("{}: {} is not set: both arms have their own ({} and {}); "
                                   "set those",
                                   via, spec.key, ArmLinksKey(0, leaf), ArmLinksKey(1, leaf)),
                       source, 0, 0, ref.Display());
    } else {
      throw InputError(fmt::format("{}: {} is not set, so element {} cannot be changed: set "
                                   "the whole array",
                                   via, spec.key, ref.index),
                       source, 0, 0, ref.Display());
    }
    node = parent.get(leaf);
  }
  toml::array* array = node->as_array();
  if (!array) {
    throw InputError(fmt::format("{}: {} = {} is not an array", via, spec.key, NodeText(*node)),
                     source, 0, 0, ref.Display());
  }
  if (static_cast<size_t>(ref.index) >= array->size()) {
    throw InputError(fmt::format("{}: index {} is out of range: {} has {} entries", via, ref.index,
                                 spec.key, array->size()),
                     source, 0, 0, ref.Display());
  }
  array->replace(array->cbegin() + ref.index, std::move(value));
}

// Set() and SetNumber() check the changed key with the file rules before committing.
void CheckOne(const Impl& doc, const KeySpec& spec) {
  Resolver r(doc);
  r.Resolve(spec, false);
  r.ThrowIfAny();
}

void RecordOverride(Impl& doc, const KeyRef& ref, Impl::Override o) {
  if (ref.index < 0) {
    const std::string prefix = ref.base + "[";
    for (auto it = doc.overrides.begin(); it != doc.overrides.end();) {
      it = it->first.rfind(prefix, 0) == 0 ? doc.overrides.erase(it) : std::next(it);
    }
  }
  doc.overrides[ref.Display()] = std::move(o);
}

// "" or the first reason why `s` cannot be written as a scenario file.
std::string UnrepresentableReason(const Scenario& s) {
  // Links may differ between the arms (chaser.arm1_links, chaser.arm2_links); the tip
  // radius and the mount are one key for both.
  const dynamics::Arm& a = s.model.robot.arms[0];
  const dynamics::Arm& b = s.model.robot.arms[1];
  if (a.tip_radius != b.tip_radius) return "the arms have different tip radii";
  if (a.mount.x() != -b.mount.x() || a.mount.y() != b.mount.y())
    return "the mounts are not mirror images (-s, h) and (s, h)";
  return "";
}

}  // namespace

// ---------------------------------------------------------------------------------------

ScenarioDocument::ScenarioDocument() : impl_(std::make_unique<Impl>()) {
  impl_->source = "<empty>";
}
ScenarioDocument::ScenarioDocument(const ScenarioDocument& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
ScenarioDocument& ScenarioDocument::operator=(const ScenarioDocument& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
ScenarioDocument::ScenarioDocument(ScenarioDocument&&) noexcept = default;
ScenarioDocument& ScenarioDocument::operator=(ScenarioDocument&&) noexcept = default;
ScenarioDocument::~ScenarioDocument() = default;

const std::string& ScenarioDocument::source_name() const { return impl_->source; }

ScenarioDocument ScenarioDocument::FromFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open scenario file '" + path + "'", path, 0, 0, "");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError("cannot read scenario file '" + path + "'", path, 0, 0, "");
  return FromString(text.str(), path);
}

ScenarioDocument ScenarioDocument::FromString(const std::string& text,
                                              const std::string& source_name) {
  ScenarioDocument doc;
  doc.impl_->source = source_name;
  try {
    doc.impl_->root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const int line = static_cast<int>(e.source().begin.line);
    const int column = static_cast<int>(e.source().begin.column);
    throw InputError(
        fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, line, column, e.description()),
        source_name, line, column, "");
  }
  doc.impl_->RecordPositions(doc.impl_->root, "");
  return doc;
}

ScenarioDocument ScenarioDocument::FromScenario(const Scenario& scenario) {
  if (std::string why = UnrepresentableReason(scenario); !why.empty())
    throw std::invalid_argument("scenario '" + scenario.name + "' has no file form: " + why);
  ScenarioDocument doc;
  doc.impl_->source = "scenario '" + scenario.name + "'";
  for (const KeySpec& spec : Schema()) {
    const Value v = spec.access.get(scenario);
    if (IsAbsent(v)) continue;
    InsertValue(doc.impl_->Parent(spec.key, doc.impl_->source), LastSegment(spec.key),
                ToFileUnits(spec, v));
  }
  return doc;
}

void ScenarioDocument::Set(const std::string& assignment) {
  const std::string source = "--set";
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) {
    throw InputError(
        fmt::format("--set {}: expected key=value, e.g. --set target.offset=0.015", assignment),
        source, 0, 0, "");
  }
  const std::string key = Trim(assignment.substr(0, eq));
  const std::string text = Trim(assignment.substr(eq + 1));
  if (key.empty()) {
    throw InputError(fmt::format("--set {}: the key before '=' is empty; expected key=value, "
                                 "e.g. --set target.offset=0.015",
                                 assignment),
                     source, 0, 0, "");
  }
  const std::string via = fmt::format("--set {}={}", key, text);
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, source, via);

  // The value in TOML syntax; a string key also takes a bare word (integrator.name=rk4).
  toml::table parsed;
  const toml::node* node = nullptr;
  try {
    parsed = toml::parse("value = " + text, source);
    if (parsed.size() == 1) node = parsed.get("value");
  } catch (const toml::parse_error&) {
    node = nullptr;
  }
  const bool string_key = spec.kind == Kind::kString || spec.kind == Kind::kEnum;
  if (string_key && ref.index < 0 && (!node || !node->is_string()) &&
      text.find_first_of("\"'\n") == std::string::npos) {
    parsed = toml::table{};
    parsed.insert_or_assign("value", text);
    node = parsed.get("value");
  }
  if (!node) {
    throw InputError(fmt::format("{}: cannot read '{}' as a TOML value (numbers: 1.5, arrays: "
                                 "[1, 2], strings: \"text\", booleans: true)",
                                 via, text),
                     source, 0, 0, ref.Display());
  }

  Impl next = *impl_;
  if (ref.index >= 0) {
    if (spec.kind != Kind::kNumberArray) {
      throw InputError(
          fmt::format("{}: {} is not an array, write --set {}=value", via, spec.key, spec.key),
          source, 0, 0, ref.Display());
    }
    if (!node->is_number()) {
      throw InputError(fmt::format("{}: {} = {} is {}: expected a number{}", via, ref.Display(),
                                   NodeText(*node), TypeName(*node), UnitSuffix(spec)),
                       source, 0, 0, ref.Display());
    }
    SetElement(next, spec, ref, std::move(*parsed.get("value")), source, via);
  } else {
    next.Parent(spec.key, source)
        .insert_or_assign(LastSegment(spec.key), std::move(*parsed.get("value")));
  }
  RecordOverride(next, ref, {source, via});
  CheckOne(next, spec);
  *impl_ = std::move(next);
}

void ScenarioDocument::SetNumber(const std::string& key, double value) {
  const std::string source = "SetNumber";
  const std::string via = fmt::format("SetNumber({}, {})", key, NumberText(value));
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, source, via);
  if (!IsNumericSpec(spec, ref)) ThrowNotNumeric(spec, ref, source, via);

  Impl next = *impl_;
  if (spec.kind == Kind::kInteger) {
    if (!(std::isfinite(value) && value == std::floor(value) && std::abs(value) < 0x1p63)) {
      throw InputError(fmt::format("{}: {} = {} must be an integer", via, key, NumberText(value)),
                       source, 0, 0, key);
    }
    next.Parent(spec.key, source)
        .insert_or_assign(LastSegment(spec.key), static_cast<std::int64_t>(value));
  } else if (ref.index >= 0) {
    SetElement(next, spec, ref, toml::value<double>(value), source, via);
  } else {
    next.Parent(spec.key, source).insert_or_assign(LastSegment(spec.key), value);
  }
  RecordOverride(next, ref, {source, via});
  CheckOne(next, spec);
  *impl_ = std::move(next);
}

double ScenarioDocument::GetNumber(const std::string& key) const {
  const std::string via = "GetNumber(" + key + ")";
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, impl_->source, via);
  if (!IsNumericSpec(spec, ref)) ThrowNotNumeric(spec, ref, impl_->source, via);
  Resolver r(*impl_);
  std::optional<Value> v = r.Resolve(spec, true);
  // An arm without its own links key has the shared one.
  if (v && IsAbsent(*v) && !spec.inherits.empty()) v = r.Resolve(*FindSpec(spec.inherits), true);
  r.ThrowIfAny();
  if (IsAbsent(*v)) {
    const std::string leaf = LastSegment(spec.key);
    throw InputError(fmt::format("{}: {} is not set: both arms have their own ({} and {})", via,
                                 spec.key, ArmLinksKey(0, leaf), ArmLinksKey(1, leaf)),
                     impl_->source, 0, 0, key);
  }
  if (const auto* d = std::get_if<double>(&*v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&*v)) return static_cast<double>(*i);
  const auto& a = std::get<std::vector<double>>(*v);
  if (static_cast<size_t>(ref.index) >= a.size()) {
    throw InputError(fmt::format("{}: index {} is out of range: {} has {} entries", via, ref.index,
                                 spec.key, a.size()),
                     impl_->source, 0, 0, key);
  }
  return a[ref.index];
}

bool ScenarioDocument::IsNumericKey(const std::string& key) const {
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec* spec = ref.ok ? FindSpec(ref.base) : nullptr;
  if (!spec || !IsNumericSpec(*spec, ref)) return false;
  if (ref.index < 0) return true;
  Resolver r(*impl_);
  std::optional<Value> v = r.Resolve(*spec, false);
  if (v && IsAbsent(*v) && !spec->inherits.empty()) v = r.Resolve(*FindSpec(spec->inherits), false);
  return v && !IsAbsent(*v) &&
         static_cast<size_t>(ref.index) < std::get<std::vector<double>>(*v).size();
}

bool ScenarioDocument::IsIntegerKey(const std::string& key) const {
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec* spec = ref.ok ? FindSpec(ref.base) : nullptr;
  return spec && spec->kind == Kind::kInteger;
}

Scenario ScenarioDocument::Build() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  Scenario s;
  for (size_t i = 0; i < values.size(); ++i) {
    const KeySpec& spec = Schema()[i];
    spec.access.set(s, ToScenarioUnits(spec, values[i]));
  }
  if (std::string error = s.Validate(); !error.empty()) {
    // Validate() starts its messages with the key in TOML terms; locate that key.
    std::string key;
    if (error.rfind("initial geometry", 0) == 0) {
      key = "target.offset";
    } else {
      const size_t end = error.find_first_of(" :");
      const KeyRef ref = ParseKeyRef(error.substr(0, end));
      if (ref.ok && FindSpec(ref.base)) key = ref.Display();
    }
    const Problem p =
        key.empty() ? Problem{"", error, impl_->source, 0, 0, ""} : Resolver(*impl_).At(key, error);
    throw InputError(p.Text(), p.source, p.line, p.column, key);
  }
  return s;
}

std::string ScenarioDocument::ToToml() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  std::string out = "# The resolved scenario: every key, with defaults filled in.\n";
  std::string table;
  for (size_t i = 0; i < values.size(); ++i) {
    const KeySpec& spec = Schema()[i];
    if (IsAbsent(values[i])) continue;
    const size_t dot = spec.key.rfind('.');
    if (const std::string t = spec.key.substr(0, dot); t != table) {
      out += "\n[" + t + "]\n";
      table = t;
    }
    std::string line = spec.key.substr(dot + 1) + " = " + ValueText(values[i]);
    if (!spec.unit.empty()) line += "  # " + spec.unit;
    out += line + "\n";
  }
  return out;
}

nlohmann::json ScenarioDocument::ToJson() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  nlohmann::json out = nlohmann::json::object();
  for (size_t i = 0; i < values.size(); ++i) {
    if (IsAbsent(values[i])) continue;
    const std::vector<std::string> parts = SplitKey(Schema()[i].key);
    nlohmann::json* object = &out;
    for (size_t j = 0; j + 1 < parts.size(); ++j) object = &(*object)[parts[j]];
    (*object)[parts.back()] = JsonValue(values[i]);
  }
  return out;
}

std::string ScenarioDocument::Hash() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a 64
  for (size_t i = 0; i < values.size(); ++i) {
    if (IsAbsent(values[i])) continue;  // so files without per-arm links keep their hash
    for (const char c : Schema()[i].key + "=" + ValueText(values[i]) + "\n") {
      hash ^= static_cast<unsigned char>(c);
      hash *= 1099511628211ull;
    }
  }
  return fmt::format("{:016x}", hash);
}

std::string SchemaMarkdown() {
  std::string out;
  std::string table;
  for (const KeySpec& spec : Schema()) {
    if (const std::string t = spec.key.substr(0, spec.key.rfind('.')); t != table) {
      out += fmt::format("{}### `[{}]`\n\n", out.empty() ? "" : "\n", t);
      out += "| Key | Type | Unit | Default | Allowed | Meaning |\n";
      out += "| --- | --- | --- | --- | --- | --- |\n";
      table = t;
    }
    std::string allowed;
    switch (spec.kind) {
      case Kind::kNumber:
      case Kind::kInteger:
        allowed = RangeText(spec);
        break;
      case Kind::kBool:
        allowed = "`true`, `false`";
        break;
      case Kind::kString:
        allowed = "non-empty";
        break;
      case Kind::kEnum:
        for (const std::string& c : spec.choices) {
          allowed += allowed.empty() ? "`" : ", `";
          allowed += QuotedText(c) + "`";
        }
        break;
      case Kind::kNumberArray:
        allowed = spec.size == kPair ? "2 entries"
                                     : fmt::format("{} to {} entries", dynamics::kMinLinksPerArm,
                                                   dynamics::kMaxLinksPerArm);
        if (spec.min || spec.max) allowed += ", each " + RangeText(spec);
        break;
    }
    const std::string fallback = spec.fallback            ? "`" + ValueText(*spec.fallback) + "`"
                                 : !spec.inherits.empty() ? "`" + spec.inherits + "`"
                                                          : std::string("**required**");
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", spec.key, KindName(spec),
                       spec.unit.empty() ? "-" : spec.unit, fallback, allowed, spec.description);
  }
  return out;
}

std::string LinkFileKey(const Scenario& scenario, int arm, std::string_view field) {
  return SameLinkField(scenario, LinkMember(field)) ? kSharedLinks + std::string(field)
                                                    : ArmLinksKey(arm, field);
}

std::string CheckSchemaRanges(const Scenario& scenario) {
  for (const KeySpec& spec : Schema()) {
    const Value v = spec.access.get(scenario);
    if (IsAbsent(v)) continue;
    std::string problem;
    switch (spec.kind) {
      case Kind::kNumber:
        problem = NumberProblem(spec, spec.key, std::get<double>(v), spec.scale);
        break;
      case Kind::kInteger:
        problem =
            NumberProblem(spec, spec.key, static_cast<double>(std::get<std::int64_t>(v)), 1.0);
        break;
      case Kind::kBool:
        break;
      case Kind::kString:
      case Kind::kEnum:
        problem = StringProblem(spec, spec.key, std::get<std::string>(v));
        break;
      case Kind::kNumberArray: {
        const auto& a = std::get<std::vector<double>>(v);
        problem = SizeProblem(spec, spec.key, a.size(), ValueText(ToFileUnits(spec, v)));
        for (size_t i = 0; i < a.size() && problem.empty(); ++i)
          problem = NumberProblem(spec, fmt::format("{}[{}]", spec.key, i), a[i], spec.scale);
        break;
      }
    }
    if (!problem.empty()) return problem;
  }
  return "";
}

}  // namespace recap::planner
