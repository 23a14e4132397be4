// Offline tuning of the capture controller's parameters (θ_p, θ_h, k_h, approach speed):
// find the values that capture fastest, subject to optional limits on peak contact force,
// peak joint torque and peak base attitude. The controller itself stays parameter-free: the
// result is a set of scenario values.
//
//   TuningOptions o;
//   o.parameters = {{TuningParameter::kThetaH, 5, 90}, {TuningParameter::kKh, 1, 20}};
//   o.optimizer.algorithm = "direct-l+bobyqa";  o.optimizer.max_evaluations = 60;
//   TuningResult r = Tune(PaperSimulationScenario(), o);
//   r.best.values   // file units: degrees for the angles, m/s for the approach speed
//
// The objective of one run (CaptureObjective):
//   CAPTURED            t_c
//   ESCAPED, TIMEOUT    t_max + t_max · (|v_t − v_G| + |ω_t| r_t) / (|v_t0| + |ω_t0| r_t)
//                       at the end of the run: a run that failed but left the target slow
//                       ranks better than one that left it fast, so the optimiser is not
//                       blind outside the capture region;
//   FAULT               3 t_max.
// With `robust.samples` = N > 0 the objective is the mean (or `robust.quantile`) over N
// targets drawn once, before the search, from a generator seeded with robust.seed (common
// random numbers: every evaluation sees the same N targets, so the objective is a
// deterministic function of the parameters). The N runs of one evaluation go in parallel on
// `threads` threads; each result lands in its own slot, so the numbers do not depend on the
// thread count. The constraint values are the worst over the N samples.
//
// The Ipopt back-end ("ipopt") minimises a smooth surrogate instead: the softened capture
// time T_soft = ∫ E/(E + E_c) dt over the run, E = ½ m_t |v_t − v_G|² + ½ I_t ω_t², E_c =
// soft_energy_fraction · E(0). It counts time while the target still moves relative to the
// chaser, falls smoothly as impacts damp it, and is continuous in the parameters where t_c
// jumps (a capture one impact earlier or later). Its runs use the tighter integrator
// tolerance `surrogate_rtol`, and Tune reports the true t_c at the surrogate's optimum.
//
// Pitfalls:
// - `shorten_runs` (nominal only, N ≤ 1): once a capture at t_best is known, later runs stop
//   at min(t_max, 1.5 t_best + T_dwell + 1 s). A run cut there is TIMEOUT, ranked above
//   t_max, so it can never beat the best; it costs a fraction of a full failing run.
// - Parameter bounds must lie inside the scenario's allowed ranges (θ_h in (0°, 90°], k_h ≥ 1).
// - Cancellation (options.cancel, e.g. from SIGINT) stops the search and the running
//   simulations; the result keeps the best evaluation completed before it.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "recap/optimization/minimize.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {

enum class TuningParameter { kThetaP, kThetaH, kKh, kApproachSpeed };
// "theta_p", "theta_h", "k_h", "approach_speed"; the unit in files ("deg", "-", "m/s").
const char* ToString(TuningParameter p);
const char* UnitOf(TuningParameter p);
// Throws std::invalid_argument naming the allowed names.
TuningParameter ParseTuningParameter(const std::string& name);

struct ParameterRange {
  TuningParameter parameter = TuningParameter::kThetaH;
  double lower = 0.0, upper = 0.0;  // file units (degrees for the angles)
};
// The default bounds: θ_p ∈ [-30°, 30°], θ_h ∈ [5°, 90°], k_h ∈ [1, 20], speed ∈ [0.01, 0.1].
ParameterRange DefaultRange(TuningParameter p);

// The parameter's value in file units, and a copy of the scenario with it set.
double GetParameter(const Scenario& s, TuningParameter p);
void SetParameter(Scenario* s, TuningParameter p, double file_value);

struct TuningConstraints {  // each inactive when not finite
  double max_contact_force = INFINITY;  // peak |F_P| [N]
  double max_joint_torque = INFINITY;   // peak |τ_i| [N m]
  double max_base_attitude = INFINITY;  // peak |θ0| [rad]
};

// Relative spreads (a sample is nominal · (1 + spread · z), z ~ N(0, 1) clipped to ±3) for
// mass, inertia, friction and spin; absolute for the start offset [m] (nominal + spread · z).
struct TargetSpread {
  double mass = 0.0, inertia = 0.0, friction = 0.0, spin = 0.0, offset = 0.0;
};

struct RobustOptions {
  int samples = 0;          // 0: nominal tuning on the scenario as given
  TargetSpread spread;
  double quantile = -1.0;   // in (0, 1]: that quantile of the N objectives; else their mean
  std::uint64_t seed = 1;
};

struct TuningOptions {
  std::vector<ParameterRange> parameters;  // the variables, in this order
  TuningConstraints constraints;
  RobustOptions robust;
  optimization::OptimizerOptions optimizer;  // algorithm "ipopt" selects the surrogate objective
  bool shorten_runs = true;
  double soft_energy_fraction = 1e-2;  // E_c / E(0) of the Ipopt surrogate
  double surrogate_rtol = 1e-10;       // integrator rtol of the surrogate's runs
  int threads = 0;                     // 0: std::thread::hardware_concurrency()
  const std::atomic<bool>* cancel = nullptr;
  std::string Validate() const;        // "" when valid
};

// One evaluation of the tuning objective (a row of history.csv).
struct TuningEvaluation {
  int index = 0;
  std::vector<double> values;  // file units, in TuningOptions::parameters order
  double objective = 0.0;      // what the optimiser saw (the surrogate for Ipopt)
  double capture_time = NAN;   // nominal: t_c or NaN; robust: mean t_c of the captured samples
  int captured = 0, samples = 1;
  std::string outcome;         // nominal: CAPTURED, ...; robust: "k/N captured"
  double peak_contact_force = 0.0, peak_joint_torque = 0.0, peak_base_attitude = 0.0;
  double elapsed = 0.0;        // seconds since Tune started, at the end of this evaluation
};

struct TuningResult {
  TuningEvaluation best;     // the optimiser's best point
  TuningEvaluation nominal;  // the scenario's own parameter values, for comparison
  // For Ipopt: the true capture objective at the surrogate's optimum (best.objective is the
  // surrogate); empty otherwise.
  std::optional<TuningEvaluation> best_true;
  std::vector<TuningEvaluation> history;
  optimization::OptimizerResult optimizer;
  bool feasible = false;
  double wall_time = 0.0;
};

// The objective of one run (above); `reference` is the scenario the run came from.
double CaptureObjective(const RunResult& run, const Scenario& reference);
// ∫ E/(E + E_c) dt over the run's samples (trapezoidal); needs record_samples.
double SoftCaptureTime(const RunResult& run, const Scenario& scenario, double energy_fraction);

// The N robust samples (scenario copies), drawn from robust.seed; N = 0 gives {scenario}.
std::vector<Scenario> SampleTargets(const Scenario& scenario, const RobustOptions& robust);

// Called after each evaluation (from the tuning thread), e.g. for progress output.
using TuningObserver = std::function<void(const TuningEvaluation& evaluation,
                                          const TuningEvaluation& best)>;

// Throws std::invalid_argument for invalid options; see the essay above.
TuningResult Tune(const Scenario& scenario, const TuningOptions& options,
                  const TuningObserver& observer = {});

// A grid of the tuning objective: axis i takes `points` values from lower to upper
// (points = 1: lower). Row-major in axis order (the last axis varies fastest), evaluated in
// parallel; values in file units. Robust options and constraints apply as in Tune.
struct LandscapeAxis {
  ParameterRange range;
  int points = 2;
};
std::vector<TuningEvaluation> EvaluateLandscape(const Scenario& scenario,
                                                const std::vector<LandscapeAxis>& axes,
                                                const TuningOptions& options);

}  // namespace recap::planner
