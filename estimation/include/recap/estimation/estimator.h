// Fits the target's mass m_t, inertia I_t and friction mu (and optionally the contact's
// stiffness K_n and damping C_n) to an observation log, with Ceres (docs/estimation.md).
//
//   ObservationLog log = ReadObservationLog("observations.csv");
//   EstimationOptions o;                       // default: mass, inertia, friction, Huber
//   o.estimate = ParseParameterList("mass,inertia,friction");
//   EstimationResult r = Estimate(log, o);     // throws NotIdentifiable when no impact
//   for (const ParameterEstimate& p : r.parameters)
//     p.identifiable ? use(p.value, p.sd) : explain(p.reason);
//
// How (pseudocode):
//   impacts = runs of samples where the observed gap r_t + r_e - |p_t - p_e| > -margin for
//             either arm and that turn positive somewhere
//   spans   = impacts padded by `window_padding` (default: all the free flight), merged
//   windows = each span cut half-way between its impacts, pieces split at `max_window`;
//             consecutive windows of a span are linked by continuity (multiple shooting)
//   per window: unknown initial target state (6), guessed by a line fit to its free poses
//   residuals: predicted minus observed pose at every sample of every window, in sigma
//             units (window_model.h: target-only dynamics, tips interpolated from the log),
//             and the continuity defect of each linked window
//   solve: the window states alone (unlinked, parameters at their start), then everything
//          together: Levenberg-Marquardt, Schur elimination of the window states, mu >= 0
//   sigmas: the log's noise (sidecar or options); when unknown, a first fit without the
//           robust loss measures them from its residuals and a second fit uses them
//   uncertainty: ceres::Covariance of the physical parameters, converted from log m etc.
//           to physical units by the delta method (sd(m) = m sd(log m)); a rank-deficient
//           Jacobian or a relative sd > 1 makes a parameter "not identifiable", named with
//           the reason, and no number is reported for it.
// Parameters that are not estimated are held at EstimationOptions::fixed, or else at the
// sidecar's truth; K_n, C_n and epsilon must come from one of them.
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

#include "recap/estimation/observations.h"
#include "recap/estimation/window_model.h"

namespace recap::estimation {

enum class Parameter { kMass = 0, kInertia = 1, kFriction = 2, kStiffness = 3, kDamping = 4 };
inline constexpr int kNumParameters = 5;

const char* ParameterName(Parameter p);  // "mass", "inertia", ...
const char* ParameterUnit(Parameter p);  // "kg", "kg m^2", ...
double Get(const PhysicalParams& params, Parameter p);
// "mass,inertia,friction" -> the list; throws std::invalid_argument naming a bad entry.
std::vector<Parameter> ParseParameterList(const std::string& list);
LossKind ParseLoss(const std::string& name);  // "huber", "cauchy", "none"

struct EstimationOptions {
  std::vector<Parameter> estimate{Parameter::kMass, Parameter::kInertia, Parameter::kFriction};
  PhysicalParams fixed;    // values of the parameters not estimated (NAN: sidecar truth)
  PhysicalParams initial;  // starting guesses (NAN: mass 10 kg, I = m r_t^2 / 2, mu 0.3,
                           // K and C their fixed values or 1000 N/m, 10 N s/m)
  double target_radius = NAN;                   // NAN: from the sidecar
  std::array<double, kArms> tip_radius{NAN, NAN};
  double sigma_position = NAN;  // [m]; NAN: the sidecar's noise, else measured
  double sigma_angle = NAN;     // [rad]
  LossKind loss = LossKind::kHuber;
  double loss_scale = 3.0;       // sigma units of a pose residual's norm
  double window_margin = NAN;    // [m]; NAN: 2 mm + 3 sigma_position
  // [s] free flight fitted each side of an impact; infinite: all of it, the whole log as one
  // continuous trajectory (the free flight pins the velocities before and after each
  // impact down, so more of it means smaller sds).
  double window_padding = INFINITY;
  double max_window = 3.0;       // [s] longer windows are split, linked by continuity
  // false: every window has its own initial state and none is linked, so model errors
  // cannot accumulate from one window into the next, at the price of the information the
  // links carry (larger sds).
  bool link_windows = true;
  double max_step = 5e-3;        // [s] RK4 step bound
  int max_iterations = 200;      // per solve
  // Starting points: the first is the default start (impulse-momentum mass, I = m r_t^2 / 2,
  // mu = 0.3, or the given `initial` values); up to 4 more form a half-fraction 2^(3-1)
  // design around it over the physical ranges (mass x 1/1.6 and x 1.6, I = 0.2 or 0.8
  // m r_t^2, mu 0.05 or 0.6). Every start is fitted; the answer is the lowest minimum.
  int starts = 5;
  // Profile-likelihood 95 % intervals of the estimated parameters (each parameter held at
  // trial values while everything else is refitted): an interval that does not assume the
  // model linear in the parameters, as the covariance's +- 1.96 sd does.
  bool profile = true;
  int threads = 0;  // fits run in parallel (starts, profile sides); 0: the hardware's cores
};

struct ParameterEstimate {
  Parameter parameter = Parameter::kMass;
  bool identifiable = true;
  bool converged = true;  // false: the fit did not converge, so no number (reason says so)
  std::string reason;  // why not, when !identifiable
  double value = NAN;  // physical units
  double sd = NAN;
  double truth = NAN;  // when the log has it
  // 95 % profile-likelihood interval (NAN: not computed, or a side that did not converge;
  // friction's lower end is 0 when even mu = 0 is inside).
  double profile_lower = NAN, profile_upper = NAN;
  bool profile_agrees = true;  // within 25 % of the covariance's 1.96 sd on both sides
};

// A combination that the log determines better than its parts: two parameters correlated
// beyond 0.95 fix their ratio (positive correlation) or their product (negative).
struct DeterminedCombination {
  Parameter a = Parameter::kMass, b = Parameter::kMass;
  double correlation = NAN;
  bool ratio = true;           // a / b, else a * b
  double value = NAN;
  double relative_sd = NAN;    // of the combination (the delta method)
};

// A distinct local minimum reached from one or more of the starts.
struct LocalMinimum {
  double cost = NAN;        // Ceres cost (half the robust chi-square)
  double delta_chi2 = 0.0;  // 2 (cost - best cost)
  PhysicalParams params;    // the estimated parameters there (others NAN)
  std::vector<int> starts;  // indices into EstimationResult::starts
};

struct StartRecord {
  PhysicalParams start;     // the estimated parameters' starting values (others NAN)
  double max_window = NAN;  // [s] the window length bound of its tiling
  bool converged = false;
  double final_cost = NAN;
  int iterations = 0;
  int minimum = -1;         // index into EstimationResult::minima; -1: did not converge
};

enum class Outcome {
  kEstimated,        // converged, every estimated parameter identifiable
  kNotIdentifiable,  // converged, but some parameter is not identifiable (named, no number)
  kNotConverged,     // no start converged: no number at all (exit status 3 in the CLI)
};
const char* OutcomeName(Outcome o);  // "estimated", "not_identifiable", "not_converged"

struct ImpactWindow {
  double start = 0.0, end = 0.0;
  int samples = 0;
  double max_gap = 0.0;  // largest observed r_t + r_e - |p_t - p_e| [m] (< 0: free flight)
  bool linked = false;   // continuous with the next window
  double defect = NAN;   // linked: largest continuity defect at the solution [sigma]
};

// One fitted pose's residual, predicted minus observed, in units of the noise sigmas (before
// the robust loss): near N(0, 1) per channel when the model and the sigmas are right.
struct PoseResidual {
  double t = 0.0;  // [s]
  int window = 0;  // index into EstimationResult::windows
  double x = 0.0, y = 0.0, theta = 0.0;
};

struct EstimationResult {
  std::vector<ParameterEstimate> parameters;  // the estimated ones, in Parameter order
  Eigen::MatrixXd correlation;                // same order; NAN rows when not identifiable
  std::vector<ImpactWindow> windows;
  std::vector<PoseResidual> residuals;  // every fitted pose, at the solution
  PhysicalParams held;  // the values used for the parameters not estimated
  PhysicalParams start;  // the starting guesses (mass: impulse-momentum balance of the log)
  double initial_cost = NAN, final_cost = NAN;
  int iterations = 0;
  bool converged = false;
  std::string solver_report;
  double sigma_position = NAN, sigma_angle = NAN;
  std::string sigma_source;  // "options", "sidecar" or "residuals"
  double reduced_chi2 = NAN;
  int num_residuals = 0;  // 3 per fitted pose and 6 per continuity link
  double wall_time = 0.0;  // [s]
  std::vector<std::string> notes;  // identifiability findings, in words
  Outcome outcome = Outcome::kEstimated;
  std::vector<StartRecord> starts;     // every start, in design order, then any retries
  double max_window = NAN;             // [s] the answer's tiling
  std::vector<LocalMinimum> minima;    // the distinct minima, lowest first (the answer: [0])
  std::vector<DeterminedCombination> combinations;  // |correlation| > 0.95
  // Findings that question the answer: a second minimum within kCloseMinimumChi2, a profile
  // interval that disagrees with the covariance.
  std::vector<std::string> warnings;
};

// A second minimum closer than this in chi-square (2 x cost) to the best is a warning.
inline constexpr double kCloseMinimumChi2 = 10.0;
// chi-square(1) 95 % quantile: the profile interval's threshold.
inline constexpr double kProfileChi2 = 3.841458820694124;

// The log cannot identify anything: no impact at all (exit status 2 in the CLI).
class NotIdentifiable : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws NotIdentifiable without an impact, std::invalid_argument for bad input (a missing
// radius or fixed value, a log too short).
EstimationResult Estimate(const ObservationLog& log, const EstimationOptions& options);

// Samples first..last, inclusive; linked: the next window starts at last + 1 and continues
// this one's trajectory.
struct WindowSpan {
  int first = 0, last = 0;
  bool linked = false;
};

// The windows the estimator would fit (exposed for tests and reports).
std::vector<WindowSpan> FindImpactWindows(const ObservationLog& log, double target_radius,
                                                   const std::array<double, kArms>& tip_radius,
                                                   const EstimationOptions& options,
                                                   double margin);

}  // namespace recap::estimation
