// A scenario: everything one capture run needs, in SI units and radians.
//
// Scenarios come from TOML files (docs/scenarios.md; scenario_io.h parses and validates
// them) or from code. The typed Scenario below is what the simulator takes; the TOML
// table it was built from (with defaults filled in) is kept beside it for reporting.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "recap/dynamics/model.h"
#include "recap/integrators/integrator.h"
#include "recap/common/units.h"

namespace recap::planner {

// What the controller may know: nothing of the target but its radius (MODEL.md 2).
struct ControlParams {
  double theta_p = 0.0;              // contact angle of the aim point [rad]
  double theta_h =
      40.0 * common::kDegToRad;  // hand path angle to the predicted target path [rad], (0, pi/2]
  double k_h = 10.0;                 // speed gain, >= 1
  double approach_speed = 0.05;      // |kv_h| of APPROACH and of rule 8 [m/s]
  double v_max = 0.2;                // clamp of the commanded tip speed [m/s]
  double v_min = 1e-3;               // below this target speed no path is predicted [m/s]
  double eta = 1e-3;                 // floor of |Q - x_p| and |x_p - p_h| [m]
  double dls_damping = 1e-3;         // lambda_d of the damped least-squares inverse
  double delta_on = 1e-6;            // controller's contact-on threshold [m]
  bool momentum_compensation = false;
  bool approach_through_first_contact = false;  // MODEL.md 5.2 option
  // Joint servo (MODEL.md 5.5).
  double kp = 500.0;      // [N m/rad]
  double kd = 100.0;      // [N m s/rad]
  double tau_max = 50.0;  // [N m]
};

// Sensing of the target (MODEL.md 5.1). rate_hz = 0: continuous control.
struct SensingParams {
  double rate_hz = 0.0;
  double delay = 0.0;           // measurement delay [s]
  double noise_position = 0.0;  // sigma_p [m]
  double noise_velocity = 0.0;  // sigma_v [m/s]
  std::uint64_t seed = 1;
};

// Outcome criteria (MODEL.md 6).
struct CaptureParams {
  double v_tol = 1e-3;          // [m/s]
  double dwell = 1.0;           // T_dwell [s]
  double escape_radius = 3.0;   // R_escape [m]
  double singular_tol = 1e-6;   // smallest singular value of J_g
  int chatter_events = 50;      // more than this many contact events ...
  double chatter_window = 0.05; // ... within this window [s] is a FAULT
};

struct InitialState {
  Eigen::Vector2d base_position = Eigen::Vector2d::Zero();
  double base_angle = 0.0;
  std::array<std::vector<double>, dynamics::kNumArms> joint_angles;  // [rad]
  // Target start: centre on the line through the two tip centres, `target_offset` from
  // their midpoint towards arm 2 (positive) or arm 1 (negative), plus `target_lateral`
  // along the perpendicular (towards +y when the tips' line is along +x).
  double target_offset = 0.02;   // [m]
  double target_lateral = 0.0;   // [m]
  double target_angle = 0.0;     // [rad]
  Eigen::Vector2d target_velocity = Eigen::Vector2d::Zero();  // [m/s]
  double target_spin = 10.0 * common::kDegToRad;                   // omega_t0 [rad/s]
};

struct RunParams {
  double t_max = 120.0;        // [s]
  double output_rate = 50.0;   // time-series samples per second (events are added)
};

// How stiff contact tightens the integrator's tolerances (docs/integrators.md): a run with
// many impacts amplifies the integration error of each, the more so the stiffer the contact,
// so with the paper's defaults (rtol 1e-8, atol 1e-10) t_c drifted by 0.09 s at K_n = 1e5 N/m.
// Scaling both by sqrt(K_ref / K_n) above K_ref = 1e3 N/m keeps t_c within 1e-3 s of the
// converged value from 1e2 to 1e7 N/m; the paper's soft contact (900 N/m) is unchanged.
inline constexpr double kToleranceReferenceStiffness = 1e3;  // [N/m]

// A problem with a scenario: the file key it concerns ("chaser.links.com[2]", "" when no one
// key is at fault) and the message, which names that key, the value and what is allowed.
struct ScenarioProblem {
  std::string key;
  std::string message;
};

struct Scenario {
  std::string name = "scenario";
  dynamics::Model model;
  InitialState initial;
  ControlParams control;
  SensingParams sensing;
  CaptureParams capture;
  RunParams run;
  integrators::IntegratorOptions integrator;
  bool contact_scaled_tolerances = true;  // integrator.contact_scaled_tolerances
  // The first problem, in file terms (schema ranges first, then what needs several keys:
  // joint counts, centres of mass within their links, the start geometry); nullopt when
  // the scenario can be run.
  std::optional<ScenarioProblem> Check() const;
  std::string Validate() const;  // Check()'s message, "" when valid
};

// Where the run starts: the tip centres with the initial joint angles, and the target's
// centre on the line through them, target_offset from their midpoint towards arm 2 and
// target_lateral along z x (that line).
struct StartGeometry {
  std::array<Eigen::Vector2d, dynamics::kNumArms> tips;
  Eigen::Vector2d target;
  double tip_distance = 0.0;
};
StartGeometry InitialGeometry(const Scenario& s);

// The integrator options a run uses: the scenario's, with rtol and atol both multiplied by
// min(1, (kToleranceReferenceStiffness / K_n)^0.75) when contact_scaled_tolerances is on and
// the law is the spring-damper (a Hunt-Crossley K_n is in other units and is not scaled),
// and CVODE's exact Jacobian kept up to 200 steps unless max_steps_between_jacobians is set.
integrators::IntegratorOptions EffectiveIntegratorOptions(const Scenario& s);

// MODEL.md 7.1 and 7.2, the same values as scenarios/paper-*.toml.
Scenario PaperSimulationScenario();
Scenario PaperExperimentScenario();

// The left-right mirror image: x -> -x, arms swapped, joint angles, spin, theta_p and the
// target offset negated (MODEL.md 5.3: the mirror has theta_p -> -theta_p).
Scenario Mirrored(const Scenario& s);

}  // namespace recap::planner
