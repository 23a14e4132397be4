// Tune() and EvaluateLandscape() (tuning.h): the capture objective, robust sampling with
// common random numbers, parallel evaluation and the bridge to Minimize().
#include "recap/planner/tuning.h"

#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <random>
#include <stdexcept>
#include <thread>

namespace recap::planner {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Runs fn(i) for i in [0, count) on up to `threads` threads. Each call writes only its own
// slot, so the outcome does not depend on the thread count. The first exception is
// rethrown after every thread has joined.
template <typename F>
void ParallelFor(int count, int threads, F&& fn) {
  threads = std::max(1, std::min(threads, count));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto worker = [&] {
    for (int i = next++; i < count && !failed; i = next++) {
      try {
        fn(i);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

int ThreadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

double InitialRelativeSpeed(const Scenario& s) {
  const double v = s.initial.target_velocity.norm() +
                   std::abs(s.initial.target_spin) * s.model.target.radius;
  return v > 1e-3 ? v : 1e-3;
}

// The objective of one sample run and what the constraints need of it.
struct SampleOutcome {
  double objective = 0.0;
  RunResult run;  // without samples
  bool cancelled = false;
};

// One evaluation's context: the samples, the options, the run length.
struct Evaluator {
  const std::vector<Scenario>* samples;
  const TuningOptions* options;
  bool surrogate = false;
  std::chrono::steady_clock::time_point start;

  TuningEvaluation Evaluate(const std::vector<double>& values, double t_max_cap, int threads,
                            bool* cancelled) const {
    const int n = static_cast<int>(samples->size());
    std::vector<SampleOutcome> out(n);
    ParallelFor(n, threads, [&](int i) {
      Scenario s = (*samples)[i];
      for (size_t k = 0; k < values.size(); ++k)
        SetParameter(&s, options->parameters[k].parameter, values[k]);
      SimulationOptions sim;
      sim.cancel = options->cancel;
      sim.record_samples = surrogate;
      if (surrogate) {
        s.integrator.rtol = std::min(s.integrator.rtol, options->surrogate_rtol);
        s.integrator.atol = std::min(s.integrator.atol, options->surrogate_rtol * 1e-2);
      } else {
        s.run.t_max = std::min(s.run.t_max, t_max_cap);
      }
      RunResult r = Simulate(s, sim);
      out[i].cancelled = options->cancel != nullptr && options->cancel->load() &&
                         r.outcome == Outcome::kFault;
      // The penalty refers to the unshortened run, so a cut run ranks like a timeout.
      out[i].objective = surrogate
                             ? SoftCaptureTime(r, (*samples)[i], options->soft_energy_fraction)
                             : CaptureObjective(r, (*samples)[i]);
      r.samples.clear();
      r.samples.shrink_to_fit();
      out[i].run = std::move(r);
    });
    TuningEvaluation e;
    e.values = values;
    e.samples = n;
    std::vector<double> objectives;
    double tc_sum = 0.0;
    for (const SampleOutcome& o : out) {
      if (o.cancelled) *cancelled = true;
      objectives.push_back(o.objective);
      if (o.run.outcome == Outcome::kCaptured) {
        ++e.captured;
        tc_sum += o.run.capture_time;
      }
      e.peak_contact_force = std::max(e.peak_contact_force, o.run.peak_contact_force);
      e.peak_joint_torque = std::max(e.peak_joint_torque, o.run.peak_joint_torque);
      e.peak_base_attitude = std::max(e.peak_base_attitude, o.run.peak_base_attitude);
    }
    if (e.captured > 0) e.capture_time = tc_sum / e.captured;
    const double q = options->robust.quantile;
    if (q > 0 && q <= 1 && n > 1) {
      // The nearest-rank quantile: the smallest value with at least q N values <= it.
      std::sort(objectives.begin(), objectives.end());
      const int rank = std::max(1, static_cast<int>(std::ceil(q * n - 1e-12)));
      e.objective = objectives[rank - 1];
    } else {
      double sum = 0.0;
      for (double v : objectives) sum += v;
      e.objective = sum / n;
    }
    e.outcome = options->robust.samples > 0 ? fmt::format("{}/{} captured", e.captured, n)
                                            : ToString(out[0].run.outcome);
    e.elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return e;
  }
};

// Constraint values c_i <= 0, scaled by their limits so that tolerances mean the same.
std::vector<double> ConstraintValues(const TuningEvaluation& e, const TuningConstraints& c) {
  std::vector<double> v;
  if (std::isfinite(c.max_contact_force))
    v.push_back((e.peak_contact_force - c.max_contact_force) / c.max_contact_force);
  if (std::isfinite(c.max_joint_torque))
    v.push_back((e.peak_joint_torque - c.max_joint_torque) / c.max_joint_torque);
  if (std::isfinite(c.max_base_attitude))
    v.push_back((e.peak_base_attitude - c.max_base_attitude) / c.max_base_attitude);
  return v;
}

bool Satisfies(const TuningEvaluation& e, const TuningConstraints& c) {
  for (double v : ConstraintValues(e, c))
    if (v > 1e-9) return false;
  return true;
}

}  // namespace

const char* ToString(TuningParameter p) {
  switch (p) {
    case TuningParameter::kThetaP: return "theta_p";
    case TuningParameter::kThetaH: return "theta_h";
    case TuningParameter::kKh: return "k_h";
    case TuningParameter::kApproachSpeed: return "approach_speed";
  }
  return "?";
}

const char* UnitOf(TuningParameter p) {
  switch (p) {
    case TuningParameter::kThetaP:
    case TuningParameter::kThetaH: return "deg";
    case TuningParameter::kKh: return "-";
    case TuningParameter::kApproachSpeed: return "m/s";
  }
  return "?";
}

TuningParameter ParseTuningParameter(const std::string& name) {
  for (TuningParameter p : {TuningParameter::kThetaP, TuningParameter::kThetaH,
                            TuningParameter::kKh, TuningParameter::kApproachSpeed})
    if (name == ToString(p)) return p;
  throw std::invalid_argument(fmt::format(
      "unknown tuning parameter '{}': allowed theta_p, theta_h, k_h, approach_speed", name));
}

ParameterRange DefaultRange(TuningParameter p) {
  switch (p) {
    case TuningParameter::kThetaP: return {p, -30.0, 30.0};
    case TuningParameter::kThetaH: return {p, 5.0, 90.0};
    case TuningParameter::kKh: return {p, 1.0, 20.0};
    case TuningParameter::kApproachSpeed: return {p, 0.01, 0.1};
  }
  return {p, 0.0, 1.0};
}

double GetParameter(const Scenario& s, TuningParameter p) {
  switch (p) {
    case TuningParameter::kThetaP: return s.control.theta_p / kDeg;
    case TuningParameter::kThetaH: return s.control.theta_h / kDeg;
    case TuningParameter::kKh: return s.control.k_h;
    case TuningParameter::kApproachSpeed: return s.control.approach_speed;
  }
  return 0.0;
}

void SetParameter(Scenario* s, TuningParameter p, double v) {
  switch (p) {
    case TuningParameter::kThetaP: s->control.theta_p = v * kDeg; break;
    case TuningParameter::kThetaH: s->control.theta_h = v * kDeg; break;
    case TuningParameter::kKh: s->control.k_h = v; break;
    case TuningParameter::kApproachSpeed: s->control.approach_speed = v; break;
  }
}

std::string TuningOptions::Validate() const {
  if (parameters.empty()) return "no parameters to tune";
  for (size_t i = 0; i < parameters.size(); ++i) {
    const ParameterRange& r = parameters[i];
    for (size_t j = 0; j < i; ++j)
      if (parameters[j].parameter == r.parameter)
        return fmt::format("parameter {} is listed twice", ToString(r.parameter));
    if (!(std::isfinite(r.lower) && std::isfinite(r.upper) && r.lower < r.upper))
      return fmt::format("bounds of {} are {}:{}: need finite lower < upper",
                         ToString(r.parameter), r.lower, r.upper);
    const bool ok = [&] {
      switch (r.parameter) {
        case TuningParameter::kThetaP: return r.lower > -90.0 && r.upper < 90.0;
        case TuningParameter::kThetaH: return r.lower > 0.0 && r.upper <= 90.0;
        case TuningParameter::kKh: return r.lower >= 1.0;
        case TuningParameter::kApproachSpeed: return r.lower > 0.0;
      }
      return false;
    }();
    if (!ok)
      return fmt::format(
          "bounds of {} are {}:{}: allowed theta_p in (-90, 90) deg, theta_h in (0, 90] deg, "
          "k_h >= 1, approach_speed > 0 m/s",
          ToString(r.parameter), r.lower, r.upper);
  }
  for (double limit : {constraints.max_contact_force, constraints.max_joint_torque,
                       constraints.max_base_attitude})
    if (!(limit > 0)) return fmt::format("a constraint limit is {}: need > 0", limit);
  if (robust.samples < 0) return "robust samples must be >= 0";
  const TargetSpread& s = robust.spread;
  for (double v : {s.mass, s.inertia, s.friction, s.spin, s.offset})
    if (!(v >= 0) || !std::isfinite(v)) return "spreads must be finite and >= 0";
  if (s.mass >= 1.0 / 3 || s.inertia >= 1.0 / 3)
    return "mass and inertia spreads must be < 1/3 (a 3-sigma sample must stay positive)";
  if (!(soft_energy_fraction > 0)) return "soft_energy_fraction must be > 0";
  if (!(surrogate_rtol > 0)) return "surrogate_rtol must be > 0";
  if (threads < 0) return "threads must be >= 0";
  return optimizer.Validate();
}

double CaptureObjective(const RunResult& run, const Scenario& reference) {
  const double t_max = reference.run.t_max;
  if (run.outcome == Outcome::kCaptured) return run.capture_time;
  if (run.outcome == Outcome::kFault) return 3 * t_max;
  const double remaining = run.final_relative_speed +
                           std::abs(run.final_target_spin) * reference.model.target.radius;
  if (!std::isfinite(remaining)) return 3 * t_max;
  return t_max + t_max * std::min(remaining / InitialRelativeSpeed(reference), 2.0);
}

double SoftCaptureTime(const RunResult& run, const Scenario& scenario, double energy_fraction) {
  if (run.outcome == Outcome::kFault || run.samples.empty()) return 3 * scenario.run.t_max;
  const double m_t = scenario.model.target.mass, i_t = scenario.model.target.inertia;
  const double m_c = scenario.model.robot.TotalMass();
  auto energy = [&](const Sample& s) {
    const Eigen::Vector2d v_rel = s.target_velocity - s.chaser_momentum / m_c;
    return 0.5 * m_t * v_rel.squaredNorm() + 0.5 * i_t * s.target_rate * s.target_rate;
  };
  const double e0 = std::max(energy(run.samples.front()), 1e-12);
  const double e_c = energy_fraction * e0;
  auto weight = [&](const Sample& s) {
    const double e = energy(s);
    return e / (e + e_c);
  };
  double integral = 0.0;
  for (size_t k = 1; k < run.samples.size(); ++k)
    integral += 0.5 * (weight(run.samples[k]) + weight(run.samples[k - 1])) *
                (run.samples[k].t - run.samples[k - 1].t);
  // A run that ended without capture counts its last state until t_max.
  if (run.outcome != Outcome::kCaptured)
    integral += std::max(0.0, scenario.run.t_max - run.samples.back().t) *
                weight(run.samples.back());
  return integral;
}

std::vector<Scenario> SampleTargets(const Scenario& scenario, const RobustOptions& robust) {
  if (robust.samples <= 0) return {scenario};
  std::vector<Scenario> out;
  const TargetSpread& sp = robust.spread;
  for (int i = 0; i < robust.samples; ++i) {
    // Each sample has its own generator from (seed, index): any sample can be replayed.
    std::seed_seq seq{static_cast<std::uint32_t>(robust.seed),
                      static_cast<std::uint32_t>(robust.seed >> 32),
                      static_cast<std::uint32_t>(i)};
    std::mt19937_64 rng(seq);
    std::normal_distribution<double> normal(0.0, 1.0);
    auto z = [&] { return std::clamp(normal(rng), -3.0, 3.0); };
    Scenario s = scenario;
    const double zm = z(), zi = z(), zf = z(), zs = z(), zo = z();
    s.model.target.mass *= 1 + sp.mass * zm;
    s.model.target.inertia *= 1 + sp.inertia * zi;
    s.model.contact.friction = std::max(0.0, s.model.contact.friction * (1 + sp.friction * zf));
    s.initial.target_spin *= 1 + sp.spin * zs;
    s.initial.target_offset += sp.offset * zo;
    s.name = fmt::format("{} sample {}", scenario.name, i);
    out.push_back(std::move(s));
  }
  return out;
}

TuningResult Tune(const Scenario& scenario, const TuningOptions& options,
                  const TuningObserver& observer) {
  if (const std::string e = options.Validate(); !e.empty())
    throw std::invalid_argument("tuning options: " + e);
  if (const std::string e = scenario.Validate(); !e.empty())
    throw std::invalid_argument("scenario: " + e);
  const bool surrogate = options.optimizer.algorithm == "ipopt";
  const std::vector<Scenario> samples = SampleTargets(scenario, options.robust);
  const int threads = ThreadCount(options.threads);
  const double t_max = scenario.run.t_max;
  const TuningConstraints& limits = options.constraints;
  Evaluator true_objective{&samples, &options, false, std::chrono::steady_clock::now()};
  Evaluator evaluator = true_objective;
  evaluator.surrogate = surrogate;

  TuningResult result;
  bool cancelled = false;
  std::vector<double> nominal_values;
  for (const ParameterRange& r : options.parameters)
    nominal_values.push_back(GetParameter(scenario, r.parameter));
  result.nominal = true_objective.Evaluate(nominal_values, t_max, threads, &cancelled);
  result.nominal.index = -1;

  const bool shorten = options.shorten_runs && !surrogate && samples.size() == 1;
  double best_capture = result.nominal.captured == 1 ? result.nominal.capture_time : NAN;
  auto cap = [&] {
    if (!shorten || !std::isfinite(best_capture)) return t_max;
    return std::min(t_max, 1.5 * best_capture + scenario.capture.dwell + 1.0);
  };

  optimization::OptimizationProblem problem;
  for (const ParameterRange& r : options.parameters) {
    problem.lower.push_back(r.lower);
    problem.upper.push_back(r.upper);
    problem.start.push_back(std::clamp(GetParameter(scenario, r.parameter), r.lower, r.upper));
  }
  const size_t num_constraints = ConstraintValues(result.nominal, limits).size();
  problem.constraints.assign(num_constraints, optimization::ConstraintKind::kInequality);
  problem.evaluate = [&](const std::vector<double>& x, std::vector<double>* c) {
    TuningEvaluation e = evaluator.Evaluate(x, cap(), threads, &cancelled);
    *c = ConstraintValues(e, limits);
    if (cancelled) return std::numeric_limits<double>::infinity();  // not a result
    e.index = static_cast<int>(result.history.size());
    if (shorten && e.captured == 1 && Satisfies(e, limits) &&
        !(e.capture_time >= best_capture))
      best_capture = e.capture_time;
    result.history.push_back(e);
    if (observer) {
      const TuningEvaluation* best = &result.history.front();
      for (const TuningEvaluation& h : result.history)
        if (Satisfies(h, limits) && (!Satisfies(*best, limits) || h.objective < best->objective))
          best = &h;
      observer(e, *best);
    }
    return e.objective;
  };
  optimization::OptimizerOptions optimizer = options.optimizer;
  optimizer.cancel = options.cancel;
  result.optimizer = optimization::Minimize(problem, optimizer);
  result.feasible = result.optimizer.feasible;
  for (const TuningEvaluation& h : result.history)
    if (h.values == result.optimizer.x) {
      result.best = h;
      break;
    }
  if (result.best.values.empty()) {
    if (result.history.empty()) {
      result.best = result.nominal;  // cancelled before the first evaluation
    } else {
      result.best = result.history.front();
    }
  }
  if (surrogate && !result.best.values.empty() && !cancelled)
    result.best_true = true_objective.Evaluate(result.best.values, t_max, threads, &cancelled);
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - true_objective.start)
          .count();
  return result;
}

std::vector<TuningEvaluation> EvaluateLandscape(const Scenario& scenario,
                                                const std::vector<LandscapeAxis>& axes,
                                                const TuningOptions& options) {
  if (axes.empty()) throw std::invalid_argument("landscape: no axes");
  TuningOptions o = options;
  o.parameters.clear();
  int count = 1;
  for (const LandscapeAxis& a : axes) {
    if (a.points < 1) throw std::invalid_argument("landscape: an axis needs >= 1 point");
    o.parameters.push_back(a.range);
    count *= a.points;
  }
  if (const std::string e = o.Validate(); !e.empty())
    throw std::invalid_argument("landscape: " + e);
  const std::vector<Scenario> samples = SampleTargets(scenario, o.robust);
  Evaluator evaluator{&samples, &o, false, std::chrono::steady_clock::now()};
  std::vector<TuningEvaluation> grid(count);
  std::atomic<bool> cancelled{false};
  ParallelFor(count, ThreadCount(o.threads), [&](int index) {
    std::vector<double> values(axes.size());
    int rest = index;
    for (int k = static_cast<int>(axes.size()) - 1; k >= 0; --k) {
      const LandscapeAxis& a = axes[k];
      const int i = rest % a.points;
      rest /= a.points;
      values[k] = a.points == 1 ? a.range.lower
                                : a.range.lower + (a.range.upper - a.range.lower) * i /
                                                      (a.points - 1);
    }
    bool c = false;
    grid[index] = evaluator.Evaluate(values, scenario.run.t_max, 1, &c);
    grid[index].index = index;
    if (c) cancelled = true;
  });
  if (cancelled) grid.clear();
  return grid;
}

}  // namespace recap::planner
