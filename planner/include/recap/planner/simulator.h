// One capture run: the controller drives the dynamics through an integrator until the
// target is captured, escapes, time runs out or something fails (MODEL.md 6).
//
//   Scenario s = ...;                      // scenario_io.h or PaperSimulationScenario()
//   RunResult r = Simulate(s);             // never throws for a run that goes wrong:
//   if (r.outcome == Outcome::kCaptured)   // a FAULT is an outcome with a reason
//     use(r.capture_time);
//
// How the run proceeds (pseudocode):
//   x = initial state; phase = APPROACH
//   loop:
//     advance the integrator to the next output sample, controller sample, measurement
//     instant or dwell end, stopping early at any located event:
//       force-law contact onset/release (delta_k = 0), controller contact on/off
//       (delta_k = delta_on rising, 0 falling), capture thresholds (|delta_dot_k|, |v_s,k|
//       = v_tol while both tips touch), escape (|p_t - r0| = R_escape), |v_t| = v_min in TRACK
//     at an event: update the contact states and the controller's phase, check chattering
//       and the generalised Jacobian, restart the integrator from the event point
//     capture: when every capture condition holds, start a dwell window of T_dwell; any
//       break cancels it; reaching its end ends the run as CAPTURED at the window's start.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cmath>
#include <string>
#include <vector>

#include "recap/integrators/integrator.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"

namespace recap::planner {

enum class Outcome { kCaptured = 0, kEscaped = 1, kTimeout = 2, kFault = 3 };
const char* ToString(Outcome outcome);

// One row of the time series (timeseries.csv), SI units.
struct Sample {
  double t = 0.0;
  Phase phase = Phase::kApproach;
  int tracking_arm = -1;
  Eigen::Vector3d base = Eigen::Vector3d::Zero();           // x0, y0, theta0
  Eigen::Vector3d base_velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d target = Eigen::Vector3d::Zero();         // x_t, y_t, theta_t
  Eigen::Vector2d target_velocity = Eigen::Vector2d::Zero();
  double target_rate = 0.0;
  Eigen::Vector2d force_on_target = Eigen::Vector2d::Zero();  // sum over arms
  double torque_on_target = 0.0;
  std::array<double, 2> penetration{0, 0}, normal_force{0, 0}, friction_force{0, 0};
  std::array<bool, 2> force_contact{false, false};
  std::array<Eigen::Vector2d, 2> tip{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  Eigen::Vector2d chaser_momentum = Eigen::Vector2d::Zero(),
                  target_momentum = Eigen::Vector2d::Zero(),
                  total_momentum = Eigen::Vector2d::Zero();
  double chaser_angular_momentum = 0.0, target_angular_momentum = 0.0,
         total_angular_momentum = 0.0;
  double kinetic_energy = 0.0, contact_potential = 0.0, energy_dissipated = 0.0;
  double actuator_work = 0.0;  // integral of tau . phi_dot since t = 0 [J]
  double min_singular_value = 0.0;
  Eigen::VectorXd joints;  // phi, arm 0 then arm 1 [rad]
  Eigen::VectorXd torques; // tau [N m]
  bool at_event = false;   // recorded at a located event rather than on the output grid
};

// A force-law contact of one arm, from onset (delta = 0 rising) to release (delta = 0
// falling), one row of events.csv. The controller sees it as an impact only if the
// penetration reaches delta_on (MODEL.md 5.2); a contact it never sees is a graze. The
// impacts of the metrics (`impacts`, `impact_sequence`) are the contacts the controller saw.
struct ImpactRecord {
  int arm = 0;
  double onset = 0.0, release = NAN;
  double controller_onset = NAN;  // delta = delta_on rising; NaN for a graze
  bool SeenByController() const { return !std::isnan(controller_onset); }
  double peak_force = 0.0;        // max |F_P| over the samples of the impact
  double normal_impulse = 0.0;    // integral of f_n dt
  double friction_impulse = 0.0;  // integral of f_t dt
  double spin_before = 0.0, spin_after = NAN;
  Eigen::Vector2d velocity_before = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_after = Eigen::Vector2d::Constant(NAN);
};

struct RunResult {
  Outcome outcome = Outcome::kFault;
  std::string message;        // why it ended (FAULT reason, ...)
  double capture_time = NAN;  // t_c, CAPTURED only
  double end_time = 0.0;
  std::array<int, 2> impacts{0, 0};  // controller contact onsets per arm (= seen contacts)
  double peak_contact_force = 0.0;   // max |F_P| [N]
  double peak_joint_torque = 0.0;    // max |tau_i| [N m]
  double peak_base_attitude = 0.0;   // max |theta0| [rad]
  double final_target_spin = 0.0;    // omega_t at the end [rad/s]
  double final_relative_speed = 0.0; // |v_t - v_G| at the end [m/s]
  double momentum_drift_linear = 0.0;   // MODEL.md 6 definitions
  double momentum_drift_angular = 0.0;
  double energy_dissipated = 0.0;    // [J]
  double min_singular_value = INFINITY;  // smallest sigma_min(J_g) seen
  double wall_time = 0.0;            // [s]
  double rtol = 0.0, atol = 0.0;     // the tolerances used (EffectiveIntegratorOptions)
  integrators::IntegratorStats stats;
  std::vector<Sample> samples;
  std::vector<ImpactRecord> impact_log;
};

// How the chaser's base velocity is integrated. kMomentum (the default) derives it from the
// conserved total momentum, so momentum holds to round-off at any tolerance; kFull integrates
// it like every other velocity, so the momentum drift measures the integration error.
enum class Formulation { kMomentum, kFull };

// Where a run's samples (every output point and every event point, in time order) go
// besides RunResult::samples: a caller that needs one figure of the time series (e.g. an
// integral) takes them here and keeps only that, with record_samples = false.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void Take(const Sample& sample) = 0;
};

// What a run keeps is the caller's choice: the metrics always; the time series in
// RunResult::samples (record_samples: recap simulate, reports, Python); each sample handed
// to a sink (sample_sink). Studies, tuning and landscapes keep the metrics only.
struct SimulationOptions {
  Formulation formulation = Formulation::kMomentum;
  bool record_samples = true;          // false: no RunResult::samples
  SampleSink* sample_sink = nullptr;   // also handed every sample (not owned)
  const std::atomic<bool>* cancel = nullptr;  // set to stop early (outcome FAULT "cancelled")
};

// Throws std::invalid_argument for a scenario that fails Validate(); otherwise every way a
// run can go wrong is reported in the result.
RunResult Simulate(const Scenario& scenario, const SimulationOptions& options = {});

// An estimate of the integration error of a run: the same scenario again at a hundredth of
// the tolerances it used (rtol not below 1e-12); the differences estimate the error of t_c
// and of the impact onsets (the reference run's own error is much smaller).
struct ErrorEstimate {
  double reference_rtol = 0.0, reference_atol = 0.0;
  bool same_outcome = false;
  Outcome reference_outcome = Outcome::kFault;
  bool same_impacts = false;      // the same sequence of impacts (controller-seen contacts)
  double capture_time = NAN;      // |t_c - t_c,ref| [s]; NaN unless both captured
  double onsets = NAN;            // max |onset - onset_ref| over the impacts [s], same_impacts
  double reference_capture_time = NAN;
};
// The scenario EstimateIntegrationError runs as its reference: contact scaling off, and a
// hundredth of the tolerances `run` used, not below rtol 1e-12.
Scenario ErrorEstimateReference(const Scenario& scenario, const RunResult& run);
ErrorEstimate EstimateIntegrationError(const Scenario& scenario, const RunResult& run,
                                       const SimulationOptions& options = {});

// What one evaluation of the capture ODE costs at the scenario's start state, in CPU
// seconds per call averaged over `calls` calls (recap bench): the right-hand side, and the
// exact Jacobian that CVODE uses instead of Size() difference quotients.
struct OdeCost {
  int size = 0;  // unknowns of the integrated state
  double rhs_s = 0.0, jacobian_s = 0.0;
};
OdeCost MeasureOdeCost(const Scenario& scenario, int calls);

// The state vector at t = 0 (dynamics::StateLayout; the scenario's InitialState holds what
// it is made from) and the approach direction (unit vector from arm 0's tip towards arm 1's).
Eigen::VectorXd InitialStateVector(const Scenario& scenario);
Eigen::Vector2d ApproachDirection(const Scenario& scenario);

}  // namespace recap::planner
