// The schema table: one entry per scenario key, in the order of docs/scenarios.md's key table.
// Over 600 lines because it is one table (about 520 lines of it): a key's whole definition
// stays in one place, and splitting the table would only scatter the keys.
#include "schema.h"

#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <utility>

namespace recap::planner::schema {
namespace {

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
}  // namespace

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
namespace {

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

}  // namespace

double dynamics::Link::*LinkMember(std::string_view leaf) {
  if (leaf == "length") return &dynamics::Link::length;
  if (leaf == "com") return &dynamics::Link::com;
  if (leaf == "mass") return &dynamics::Link::mass;
  return &dynamics::Link::inertia;
}

std::string ArmLinksKey(int arm, std::string_view leaf) {
  return fmt::format("chaser.arm{}_links.{}", arm + 1, leaf);
}
bool IsSharedLinksKey(std::string_view key) { return key.rfind(kSharedLinks, 0) == 0; }

namespace {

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
       .tuning = std::pair{-30.0, 30.0},
       .description = "contact angle theta_p of the aim point (the mirror image has -theta_p)",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.theta_p; })},
      {.key = "control.theta_h_deg",
       .unit = "deg",
       .fallback = Num(40.0),
       .min = Gt(0),
       .max = Le(90),
       .tuning = std::pair{5.0, 90.0},
       .description = "angle theta_h of the hand path to the predicted target path",
       .scale = kDeg,
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.theta_h; })},
      {.key = "control.k_h",
       .fallback = Num(10.0),
       .min = Ge(1),
       .tuning = std::pair{1.0, 20.0},
       .description = "speed gain k_h of the tracking law (Eq. 14); >= 1 reaches the "
                      "confluence point first",
       .access = DoubleField([](auto& sc) -> auto& { return sc.control.k_h; })},
      {.key = "control.approach_speed",
       .unit = "m/s",
       .fallback = Num(0.05),
       .min = Gt(0),
       .tuning = std::pair{0.01, 0.1},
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
       .description = "multiply rtol and atol by (1000 N/m / K_n)^0.75 for a spring-damper "
                      "contact stiffer than 1000 N/m, so that t_c stays within 1e-3 s of "
                      "converged up to K_n = 1e7 N/m (docs/model-notes.md); false: use them as "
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

}  // namespace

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


std::string LinkFileKey(const Scenario& scenario, int arm, std::string_view field) {
  return SameLinkField(scenario, LinkMember(field)) ? kSharedLinks + std::string(field)
                                                    : ArmLinksKey(arm, field);
}

std::optional<ScenarioProblem> CheckSchemaRanges(const Scenario& scenario) {
  for (const KeySpec& spec : Schema()) {
    const Value v = spec.access.get(scenario);
    if (IsAbsent(v)) continue;
    std::string key = spec.key;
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
        for (size_t i = 0; i < a.size() && problem.empty(); ++i) {
          key = fmt::format("{}[{}]", spec.key, i);
          problem = NumberProblem(spec, key, a[i], spec.scale);
        }
        if (problem.empty()) key = spec.key;
        break;
      }
    }
    if (!problem.empty()) return ScenarioProblem{key, problem};
  }
  return std::nullopt;
}


}  // namespace recap::planner::schema
