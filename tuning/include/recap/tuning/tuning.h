// Offline tuning of the capture controller's parameters (θ_p, θ_h, k_h, approach speed, or
// any other number key of the scenario): find the values that capture fastest, subject to
// optional limits on peak contact force, peak joint torque and peak base attitude. The
// controller itself stays parameter-free: the result is a set of scenario values.
//
//   TuningOptions o;
//   o.parameters = {DefaultRange("control.theta_h_deg"), DefaultRange("k_h")};  // keys or aliases
//   o.optimizer.algorithm = "direct-l+bobyqa";  o.optimizer.max_evaluations = 60;
//   TuningResult r = Tune(ScenarioDocument::FromFile("scenarios/paper-simulation.toml"), o);
//   r.best.values   // file units of the keys: degrees for *_deg, m/s for the approach speed
//
// Parameters are scenario keys (docs/scenarios.md). The schema is their only authority: the
// unit, the allowed range (bounds outside it are refused) and the default tuning range
// (planner::TuningRangeOf); the short names theta_p, theta_h, k_h, approach_speed are
// aliases of the keys that have a tuning range (ParameterKey). Values are set with
// ScenarioDocument::SetNumber and the scenario built from the document, so degrees and
// ranges are the schema's.
//
// The objective of one run (CaptureObjective):
//   CAPTURED            t_c
//   ESCAPED, TIMEOUT    t_max + t_max · (|v_t − v_G| + |ω_t| r_t) / (|v_t0| + |ω_t0| r_t)
//                       at the end of the run: a run that failed but left the target slow
//                       ranks better than one that left it fast, so the optimiser is not
//                       blind outside the capture region;
//   FAULT               3 t_max.
//
// Robust tuning over a study (RobustOptions::study, `recap tune --study FILE.study.toml`):
// the objective is the mean (or `quantile`) over the first `samples` samples of the study's
// [distributions], applied to the tuned scenario: sample k has the values Study::Draw(k), the
// sampler and seeds of `recap montecarlo`, and the tuned values on top. The samples are the
// same for every evaluation (common random numbers), so the objective is a deterministic
// function of the parameters. The runs of one evaluation go in parallel with the studies'
// engine (studies::ParallelFor, OpenMP); each result lands in its own slot, so the numbers do
// not depend on the thread count. The constraint values are the worst over the samples.
// SpreadStudy builds such a study from relative spreads (`--spread mass=0.1,...`).
//
// The Ipopt back-end ("ipopt") minimises a smooth surrogate instead: the softened capture
// time T_soft = ∫ E/(E + E_c) dt over the run, E = ½ m_t |v_t − v_G|² + ½ I_t ω_t², E_c =
// soft_energy_fraction · E(0). It counts time while the target still moves relative to the
// chaser, falls smoothly as impacts damp it, and is continuous in the parameters where t_c
// jumps (a capture one impact earlier or later). Its runs use the tighter integrator
// tolerance `surrogate_rtol`, and Tune reports the true t_c at the surrogate's optimum.
//
// Pitfalls:
// - `shorten_runs`: once a feasible evaluation's objective is a capture time t_best (the
//   nominal run's t_c, or a quantile of the samples' objectives that is one), later runs stop
//   at min(t_max, 1.5 t_best + T_dwell + 1 s). The nominal objective and a quantile stay
//   exact wherever they are below that limit less T_dwell, and anything above it ranks above
//   t_max, worse than the best either way (but a penalty of the cut runs: a model-based
//   optimiser may then take another path than with full runs). A stopped run is a TIMEOUT in the
//   evaluation's counts and peaks (`stopped`); an evaluation that may become the best has its
//   stopped runs run again in full, so the best's numbers are always the full runs'. A mean over
//   samples, and the Ipopt surrogate, are never shortened.
// - A sample whose drawn values the scenario rejects (an INVALID run of `recap montecarlo`)
//   is an error before the search: tuning needs every sample to be a scenario.
// - A tuned key may not also be a key of the study's distributions.
// - Cancellation (options.cancel, e.g. from SIGINT) stops the search and the running
//   simulations; the result keeps the best evaluation completed before it.
#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "recap/optimization/minimize.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/studies/study.h"

namespace recap::tuning {

// The scenario key of a parameter name: a number key of the schema as it is, or the alias
// of a key with a tuning range (theta_h -> control.theta_h_deg: the key's last segment
// without its unit suffix). Throws std::invalid_argument naming the aliases.
std::string ParameterKey(const std::string& name);

struct ParameterRange {
  std::string key;  // scenario key, "control.theta_h_deg"
  double lower = 0.0, upper = 0.0;  // file units (degrees for *_deg keys)
};
// The schema's tuning range of `name` (a key or an alias), e.g. control.theta_h_deg [5, 90].
// Throws std::invalid_argument for an unknown name or a key without a tuning range (give
// bounds then).
ParameterRange DefaultRange(const std::string& name);
// The ranges of `keys` (scenario keys, in this order): the schema's tuning range where the
// key has one, else NaN bounds for SetBounds to give (the CLI's --bounds, Python's bounds=).
std::vector<ParameterRange> RangesOf(const std::vector<std::string>& keys);
// Sets the bounds of `key` among `ranges`; false when `key` is not among them.
bool SetBounds(std::vector<ParameterRange>& ranges, const std::string& key, double lower,
               double upper);
// The first of `ranges` still without bounds, or nullptr.
const ParameterRange* FirstWithoutBounds(const std::vector<ParameterRange>& ranges);
// "deg", "m/s", "" (dimensionless): the key's unit as the schema gives it.
std::string UnitOf(const std::string& key);

struct TuningConstraints {  // each inactive when not finite
  double max_contact_force = INFINITY;  // peak |F_P| [N]
  double max_joint_torque = INFINITY;   // peak |τ_i| [N m]
  double max_base_attitude = INFINITY;  // peak |θ0| [rad]
};

// The `--spread` shorthand: relative spreads σ (a 1-sigma fraction of the nominal value) of
// the target's mass and inertia, the friction and the spin, and an absolute one of the start
// offset [m]. Each nonzero spread becomes a truncated-normal distribution of its key with
// mean = nominal, sd = σ |nominal| (offset: sd = σ), cut at mean ± 3 sd (friction at 0 from
// below): target.mass, target.inertia, contact.friction, target.spin_deg_s, target.offset.
struct TargetSpread {
  double mass = 0.0, inertia = 0.0, friction = 0.0, spin = 0.0, offset = 0.0;
  // The spread called `name` (mass, inertia, friction, spin, offset); nullptr for another
  // name. For the readers of the shorthand (the CLI's --spread, Python's spread=).
  double* Named(const std::string& name) {
    if (name == "mass") return &mass;
    if (name == "inertia") return &inertia;
    if (name == "friction") return &friction;
    if (name == "spin") return &spin;
    if (name == "offset") return &offset;
    return nullptr;
  }
};
// The study of a spread around `base` with `samples` samples and `seed`. Throws
// std::invalid_argument for a negative or non-finite spread, mass or inertia spreads of 1/3
// or more, or all spreads zero.
studies::Study SpreadStudy(const planner::ScenarioDocument& base, const TargetSpread& spread,
                           int64_t samples, uint64_t seed);

struct RobustOptions {
  // The study whose [distributions] the objective averages over; none: nominal tuning on the
  // scenario as given. Its base scenario and [study] set are not used: the distributions
  // apply to the tuned scenario.
  std::shared_ptr<const studies::Study> study;
  int64_t samples = 0;     // the first `samples` samples of the study; 0: all of them
  double quantile = -1.0;  // in (0, 1]: that quantile of the N objectives; else their mean
};

struct TuningOptions {
  std::vector<ParameterRange> parameters;  // the variables, in this order
  TuningConstraints constraints;
  RobustOptions robust;
  optimization::OptimizerOptions optimizer;  // algorithm "ipopt" selects the surrogate objective
  bool shorten_runs = true;
  double soft_energy_fraction = 1e-2;  // E_c / E(0) of the Ipopt surrogate
  double surrogate_rtol = 1e-10;       // integrator rtol of the surrogate's runs
  int threads = 0;                     // 0: studies::AvailableCpus()
  const std::atomic<bool>* cancel = nullptr;
  // "" when valid. Checks every parameter and its bounds against the scenario's schema
  // (`base` for the allowed ranges and numeric keys).
  std::string Validate(const planner::ScenarioDocument& base) const;
  // The number of samples an evaluation runs: 1 without a study.
  int64_t SampleCount() const;
};

// One evaluation of the tuning objective (a row of history.csv). The run metrics have the
// names of planner::RunMetrics() (planner/metrics.h).
struct TuningEvaluation {
  int index = 0;
  std::vector<double> values;  // file units, in TuningOptions::parameters order
  double objective = 0.0;      // what the optimiser saw (the surrogate for Ipopt) [s]
  double capture_time = NAN;   // nominal: t_c or NaN; robust: mean t_c of the captured samples
  int captured = 0, samples = 1;  // samples captured, of `samples`
  // Shortened runs: the samples whose run stopped at `run_limit` [s], below the scenario's
  // t_max, without an outcome (counted as TIMEOUT: not captured, peaks up to the limit).
  int stopped = 0;
  double run_limit = NAN;
  std::string outcome;         // nominal: CAPTURED, ...; robust: "k/N captured"
  // The worst over the samples.
  // N, N m, rad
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
  double wall_time = 0.0;  // [s]
};

// The objective of one run (above); `reference` is the scenario the run came from.
double CaptureObjective(const planner::RunResult& run, const planner::Scenario& reference);
// ∫ E/(E + E_c) dt over a run's samples (trapezoidal), E the target's kinetic energy
// relative to the chaser's centre of mass and E_c = energy_fraction x E at the first sample;
// a run that ended without capture counts its last state until t_max, a FAULT (or a run
// without samples) is 3 t_max. The sink takes the samples as the run makes them, so the
// run keeps none (the Ipopt surrogate's objective).
class SoftCaptureTimeIntegral final : public planner::SampleSink {
 public:
  SoftCaptureTimeIntegral(const planner::Scenario& scenario, double energy_fraction);
  void Take(const planner::Sample& sample) override;
  // After the run: the integral, with its outcome's tail or penalty.
  double Value(const planner::RunResult& run) const;

 private:
  double Weight(const planner::Sample& s);
  double target_mass_, target_inertia_, chaser_mass_, energy_fraction_, t_max_;
  bool started_ = false;
  double threshold_ = 0.0;  // E_c
  double last_t_ = 0.0, last_weight_ = 0.0, integral_ = 0.0;
};
// The same over a run that kept its samples (record_samples).
double SoftCaptureTime(const planner::RunResult& run, const planner::Scenario& scenario,
                       double energy_fraction);

// The documents an evaluation runs, before the tuned values are set: {base} without a study,
// else sample k of the study applied to `base` for k < SampleCount(). Throws
// std::invalid_argument naming a sample the scenario rejects.
std::vector<planner::ScenarioDocument> SampleDocuments(const planner::ScenarioDocument& base,
                                                       const TuningOptions& options);

// Called after each evaluation (from the tuning thread), e.g. for progress output.
using TuningObserver = std::function<void(const TuningEvaluation& evaluation,
                                          const TuningEvaluation& best)>;

// Throws std::invalid_argument for invalid options; see the essay above.
TuningResult Tune(const planner::ScenarioDocument& scenario, const TuningOptions& options,
                  const TuningObserver& observer = {});

// A grid of the tuning objective: axis i takes `points` values from lower to upper
// (points = 1: lower). Row-major in axis order (the last axis varies fastest), evaluated in
// parallel; values in file units. Robust options and constraints apply as in Tune.
struct LandscapeAxis {
  ParameterRange range;
  int points = 2;
};
std::vector<TuningEvaluation> EvaluateLandscape(const planner::ScenarioDocument& scenario,
                                                const std::vector<LandscapeAxis>& axes,
                                                const TuningOptions& options);

}  // namespace recap::tuning
