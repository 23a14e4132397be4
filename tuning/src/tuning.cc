// Tune() and EvaluateLandscape() (tuning.h): parameters as scenario keys, the capture
// objective, robust evaluation over a study's samples with common random numbers on the
// studies' parallel engine, and the bridge to Minimize().
#include "recap/tuning/tuning.h"

#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "recap/common/format.h"
#include "recap/studies/runner.h"

namespace recap::tuning {
namespace {

using planner::Outcome;
using planner::RunResult;
using planner::Scenario;
using planner::ScenarioDocument;

int ThreadCount(int requested) { return requested > 0 ? requested : studies::AvailableCpus(); }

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
  bool stopped = false;  // a TIMEOUT at a run limit below the scenario's t_max
};

// One evaluation's context: the sample documents, the options, the run length.
struct Evaluator {
  const std::vector<ScenarioDocument>* samples;
  const TuningOptions* options;
  bool surrogate = false;
  std::chrono::steady_clock::time_point start;

  SampleOutcome RunOne(const ScenarioDocument& sample, const std::vector<double>& values,
                       double t_max_cap) const {
    SampleOutcome out;
    ScenarioDocument doc = sample;
    Scenario s;
    try {
      for (size_t k = 0; k < values.size(); ++k)
        doc.SetNumber(options->parameters[k].key, values[k]);
      s = doc.Build();
    } catch (const common::ParseError& e) {
      // A cross-key check the tuned values break: the worst objective, like a FAULT.
      out.run.outcome = Outcome::kFault;
      out.run.message = e.what();
      out.objective = 3 * sample.Build().run.t_max;
      return out;
    }
    const Scenario reference = s;  // the penalty refers to the unshortened run
    planner::SimulationOptions sim;
    sim.cancel = options->cancel;
    // The surrogate integrates the samples as they come; no evaluation keeps them.
    sim.record_samples = false;
    SoftCaptureTimeIntegral soft(reference, options->soft_energy_fraction);
    if (surrogate) {
      sim.sample_sink = &soft;
      s.integrator.rtol = std::min(s.integrator.rtol, options->surrogate_rtol);
      s.integrator.atol = std::min(s.integrator.atol, options->surrogate_rtol * 1e-2);
    } else {
      s.run.t_max = std::min(s.run.t_max, t_max_cap);
    }
    RunResult r = planner::Simulate(s, sim);
    out.cancelled = options->cancel != nullptr && options->cancel->load() &&
                    r.outcome == Outcome::kFault;
    out.objective = surrogate ? soft.Value(r) : CaptureObjective(r, reference);
    out.stopped = r.outcome == Outcome::kTimeout && s.run.t_max < reference.run.t_max;
    out.run = std::move(r);
    return out;
  }

  // Each sample's steps in this evaluator's last evaluation. The next one starts the costliest
  // first, so that the threads finish together instead of one waiting for the other's last
  // long run (each run's numbers do not depend on the order).
  std::vector<long> last_steps;

  // The runs of every sample at `values`, each stopped at `t_max_cap`.
  std::vector<SampleOutcome> RunSamples(const std::vector<double>& values, double t_max_cap,
                                        int threads) {
    const size_t n = samples->size();
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t{0});
    if (last_steps.size() == n)
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return last_steps[a] > last_steps[b]; });
    std::vector<SampleOutcome> out(n);
    studies::ParallelFor(static_cast<int64_t>(n), threads, [&](int64_t k) {
      const size_t i = order[static_cast<size_t>(k)];
      out[i] = RunOne((*samples)[i], values, t_max_cap);
    });
    last_steps.resize(n);
    for (size_t i = 0; i < n; ++i) last_steps[i] = out[i].run.stats.steps;
    return out;
  }

  TuningEvaluation Evaluate(const std::vector<double>& values, double t_max_cap, int threads,
                            bool* cancelled) {
    return Summarise(values, t_max_cap, RunSamples(values, t_max_cap, threads), cancelled);
  }

  bool QuantileObjective() const {
    const double q = options->robust.quantile;
    return samples->size() == 1 || (q > 0 && q <= 1);
  }

  // The evaluation of `stopped` (from Evaluate) with the runs it stopped early run again to
  // the scenario's t_max: its objective stays, its counts and peaks become the full runs'.
  TuningEvaluation Complete(const TuningEvaluation& stopped, std::vector<SampleOutcome> out,
                            double t_max, int threads, bool* cancelled) const {
    std::vector<int64_t> again;
    for (size_t i = 0; i < out.size(); ++i)
      if (out[i].stopped) again.push_back(static_cast<int64_t>(i));
    studies::ParallelFor(static_cast<int64_t>(again.size()), threads, [&](int64_t k) {
      const size_t i = static_cast<size_t>(again[static_cast<size_t>(k)]);
      out[i] = RunOne((*samples)[i], stopped.values, INFINITY);
    });
    TuningEvaluation e = Summarise(stopped.values, t_max, out, cancelled);
    e.index = stopped.index;
    return e;
  }

  TuningEvaluation Summarise(const std::vector<double>& values, double t_max_cap,
                             const std::vector<SampleOutcome>& out, bool* cancelled) const {
    const int64_t n = static_cast<int64_t>(out.size());
    TuningEvaluation e;
    e.values = values;
    e.samples = static_cast<int>(n);
    e.run_limit = t_max_cap;
    std::vector<double> objectives;
    double tc_sum = 0.0;
    for (const SampleOutcome& o : out) {
      if (o.cancelled) *cancelled = true;
      if (o.stopped) ++e.stopped;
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
    if (QuantileObjective() && n > 1) {
      const double q = options->robust.quantile;
      // The nearest-rank quantile: the smallest value with at least q N values <= it.
      std::sort(objectives.begin(), objectives.end());
      const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(q * n - 1e-12)));
      e.objective = objectives[static_cast<size_t>(rank - 1)];
    } else {
      double sum = 0.0;
      for (double v : objectives) sum += v;
      e.objective = sum / static_cast<double>(n);
    }
    e.outcome = options->robust.study ? fmt::format("{}/{} captured", e.captured, n)
                                      : planner::ToString(out[0].run.outcome);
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

std::string AliasList() {
  std::string list;
  for (const std::string& key : planner::TunableKeys())
    list += fmt::format("{}{} ({})", list.empty() ? "" : ", ", planner::KeyAlias(key), key);
  return list;
}

}  // namespace

std::string ParameterKey(const std::string& name) {
  for (const std::string& key : planner::TunableKeys())
    if (name == key || name == planner::KeyAlias(key)) return key;
  if (ScenarioDocument().IsNumericKey(name) && name.find('[') == std::string::npos) return name;
  throw std::invalid_argument(fmt::format(
      "unknown tuning parameter '{}': give a number key of the scenario (docs/scenarios.md) "
      "or one of the aliases {}",
      name, AliasList()));
}

ParameterRange DefaultRange(const std::string& name) {
  const std::string key = ParameterKey(name);
  const std::optional<planner::TuningRange> range = planner::TuningRangeOf(key);
  if (!range)
    throw std::invalid_argument(fmt::format(
        "{} has no tuning range in the schema: give its bounds (--bounds {}=LOW:HIGH)", key, key));
  return {key, range->lower, range->upper};
}

std::vector<ParameterRange> RangesOf(const std::vector<std::string>& keys) {
  std::vector<ParameterRange> ranges;
  for (const std::string& key : keys) {
    const std::optional<planner::TuningRange> range = planner::TuningRangeOf(key);
    ranges.push_back(range ? ParameterRange{key, range->lower, range->upper}
                           : ParameterRange{key, NAN, NAN});
  }
  return ranges;
}

bool SetBounds(std::vector<ParameterRange>& ranges, const std::string& key, double lower,
               double upper) {
  bool found = false;
  for (ParameterRange& r : ranges) {
    if (r.key != key) continue;
    r.lower = lower;
    r.upper = upper;
    found = true;
  }
  return found;
}

const ParameterRange* FirstWithoutBounds(const std::vector<ParameterRange>& ranges) {
  for (const ParameterRange& r : ranges)
    if (std::isnan(r.lower) || std::isnan(r.upper)) return &r;
  return nullptr;
}

std::string UnitOf(const std::string& key) { return planner::KeyUnit(key); }

studies::Study SpreadStudy(const ScenarioDocument& base, const TargetSpread& spread,
                           int64_t samples, uint64_t seed) {
  struct Entry {
    const char* key;
    double sigma;
    bool relative;
    bool non_negative;
  };
  const Entry entries[] = {{"target.mass", spread.mass, true, false},
                           {"target.inertia", spread.inertia, true, false},
                           {"contact.friction", spread.friction, true, true},
                           {"target.spin_deg_s", spread.spin, true, false},
                           {"target.offset", spread.offset, false, false}};
  for (const Entry& e : entries)
    if (!(e.sigma >= 0) || !std::isfinite(e.sigma))
      throw std::invalid_argument(
          fmt::format("spread of {} is {}: need finite and >= 0", e.key, e.sigma));
  if (spread.mass >= 1.0 / 3 || spread.inertia >= 1.0 / 3)
    throw std::invalid_argument(
        "mass and inertia spreads must be < 1/3 (a 3-sigma sample must stay positive)");
  std::vector<studies::Distribution> distributions;
  for (const Entry& e : entries) {
    const double nominal = base.GetNumber(e.key);
    const double sd = e.relative ? e.sigma * std::abs(nominal) : e.sigma;
    if (!(sd > 0)) continue;
    studies::Distribution d;
    d.key = e.key;
    d.kind = studies::DistributionKind::kTruncatedNormal;
    d.a = nominal;
    d.b = sd;
    d.min = e.non_negative ? std::max(0.0, nominal - 3 * sd) : nominal - 3 * sd;
    d.max = nominal + 3 * sd;
    distributions.push_back(d);
  }
  if (distributions.empty())
    throw std::invalid_argument(
        "the spread is zero for every key: give a nonzero one (mass, inertia, friction, spin, "
        "offset)");
  return studies::Study::FromDistributions(base, std::move(distributions), samples, seed,
                                           "--spread");
}

int64_t TuningOptions::SampleCount() const {
  if (!robust.study) return 1;
  return robust.samples > 0 ? robust.samples : robust.study->samples();
}

std::string TuningOptions::Validate(const ScenarioDocument& base) const {
  if (parameters.empty()) return "no parameters to tune";
  for (size_t i = 0; i < parameters.size(); ++i) {
    const ParameterRange& r = parameters[i];
    for (size_t j = 0; j < i; ++j)
      if (parameters[j].key == r.key) return fmt::format("parameter {} is listed twice", r.key);
    if (!base.IsNumericKey(r.key) || base.IsIntegerKey(r.key) ||
        r.key.find('[') != std::string::npos)
      return fmt::format("parameter {}: not a real-valued number key of the scenario", r.key);
    if (!(std::isfinite(r.lower) && std::isfinite(r.upper) && r.lower < r.upper))
      return fmt::format("bounds of {} are {}:{}: need finite lower < upper", r.key,
                         common::FormatNumber(r.lower), common::FormatNumber(r.upper));
    for (double v : {r.lower, r.upper}) {
      ScenarioDocument copy = base;
      try {
        copy.SetNumber(r.key, v);
      } catch (const common::ParseError& e) {
        return fmt::format("bounds of {} are {}:{}: {}", r.key, common::FormatNumber(r.lower),
                           common::FormatNumber(r.upper), e.what());
      }
    }
    if (robust.study) {
      const std::vector<std::string> keys = robust.study->keys();
      if (std::find(keys.begin(), keys.end(), r.key) != keys.end())
        return fmt::format("parameter {} is also a distribution of the study {}: tune it or "
                           "sample it, not both",
                           r.key, robust.study->source_name());
    }
  }
  for (double limit : {constraints.max_contact_force, constraints.max_joint_torque,
                       constraints.max_base_attitude})
    if (!(limit > 0)) return fmt::format("a constraint limit is {}: need > 0", limit);
  if (robust.samples < 0) return "robust samples must be >= 0";
  if (robust.samples > 0 && !robust.study)
    return "robust samples need a study (--study FILE or --spread) to draw them from";
  if (robust.study && robust.samples > robust.study->samples())
    return fmt::format("robust samples {}: the study {} has {}", robust.samples,
                       robust.study->source_name(), robust.study->samples());
  if (robust.quantile != -1.0 && !(robust.quantile > 0 && robust.quantile <= 1))
    return fmt::format("quantile {}: allowed > 0 and <= 1", robust.quantile);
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

SoftCaptureTimeIntegral::SoftCaptureTimeIntegral(const Scenario& scenario, double energy_fraction)
    : target_mass_(scenario.model.target.mass),
      target_inertia_(scenario.model.target.inertia),
      chaser_mass_(scenario.model.robot.TotalMass()),
      energy_fraction_(energy_fraction),
      t_max_(scenario.run.t_max) {}

double SoftCaptureTimeIntegral::Weight(const planner::Sample& s) {
  const Eigen::Vector2d v_rel = s.target_velocity - s.chaser_momentum / chaser_mass_;
  const double e = 0.5 * target_mass_ * v_rel.squaredNorm() +
                   0.5 * target_inertia_ * s.target_rate * s.target_rate;
  if (!started_) threshold_ = energy_fraction_ * std::max(e, 1e-12);
  return e / (e + threshold_);
}

void SoftCaptureTimeIntegral::Take(const planner::Sample& sample) {
  const double w = Weight(sample);
  if (started_) integral_ += 0.5 * (w + last_weight_) * (sample.t - last_t_);
  started_ = true;
  last_t_ = sample.t;
  last_weight_ = w;
}

double SoftCaptureTimeIntegral::Value(const RunResult& run) const {
  if (run.outcome == Outcome::kFault || !started_) return 3 * t_max_;
  // A run that ended without capture counts its last state until t_max.
  if (run.outcome != Outcome::kCaptured)
    return integral_ + std::max(0.0, t_max_ - last_t_) * last_weight_;
  return integral_;
}

double SoftCaptureTime(const RunResult& run, const Scenario& scenario, double energy_fraction) {
  SoftCaptureTimeIntegral integral(scenario, energy_fraction);
  for (const planner::Sample& s : run.samples) integral.Take(s);
  return integral.Value(run);
}

std::vector<ScenarioDocument> SampleDocuments(const ScenarioDocument& base,
                                              const TuningOptions& options) {
  if (!options.robust.study) return {base};
  const studies::Study& study = *options.robust.study;
  std::vector<ScenarioDocument> out;
  const int64_t n = options.SampleCount();
  for (int64_t k = 0; k < n; ++k) {
    try {
      ScenarioDocument doc = study.ApplyTo(base, study.Draw(k));
      doc.Build();
      out.push_back(std::move(doc));
    } catch (const common::ParseError& e) {
      throw std::invalid_argument(fmt::format(
          "sample {} of {} is not a valid scenario (an INVALID run of recap montecarlo; "
          "truncated-normal keeps draws inside a key's range): {}",
          k, study.source_name(), e.what()));
    }
  }
  return out;
}

TuningResult Tune(const ScenarioDocument& scenario_doc, const TuningOptions& options,
                  const TuningObserver& observer) {
  if (const std::string e = options.Validate(scenario_doc); !e.empty())
    throw std::invalid_argument("tuning options: " + e);
  const Scenario scenario = scenario_doc.Build();
  const bool surrogate = options.optimizer.algorithm == "ipopt";
  const std::vector<ScenarioDocument> samples = SampleDocuments(scenario_doc, options);
  const int threads = ThreadCount(options.threads);
  const double t_max = scenario.run.t_max;
  const TuningConstraints& limits = options.constraints;
  Evaluator true_objective{&samples, &options, false, std::chrono::steady_clock::now(), {}};
  Evaluator evaluator = true_objective;
  evaluator.surrogate = surrogate;

  TuningResult result;
  bool cancelled = false;
  std::vector<double> nominal_values;
  for (const ParameterRange& r : options.parameters)
    nominal_values.push_back(scenario_doc.GetNumber(r.key));
  result.nominal = true_objective.Evaluate(nominal_values, t_max, threads, &cancelled);
  result.nominal.index = -1;

  // Shortened runs (tuning.h): once a feasible evaluation's objective is a capture time
  // t_best, later runs stop at 1.5 t_best + T_dwell + 1 s. That leaves an order statistic of
  // the samples' objectives (the nominal run's, a quantile's) exact whenever it is below the
  // limit less T_dwell: every sample captured before it is captured in the shortened run
  // too, at the same time, and a stopped one counts above t_max as it would have counted
  // above the limit. A mean is not an order statistic, so it is never shortened.
  const bool shorten = options.shorten_runs && !surrogate && evaluator.QuantileObjective();
  double dwell = scenario.capture.dwell;  // the longest of the samples'
  for (const ScenarioDocument& d : samples) dwell = std::max(dwell, d.Build().capture.dwell);
  double best_capture = NAN;  // t_best: the best feasible objective that is a capture time
  auto take_best = [&](const TuningEvaluation& e) {
    if (shorten && e.objective < t_max && Satisfies(e, limits) && !(e.objective >= best_capture))
      best_capture = e.objective;
  };
  take_best(result.nominal);
  auto cap = [&] {
    if (!shorten || !std::isfinite(best_capture)) return t_max;
    return std::min(t_max, 1.5 * best_capture + dwell + 1.0);
  };

  optimization::OptimizationProblem problem;
  for (size_t k = 0; k < options.parameters.size(); ++k) {
    const ParameterRange& r = options.parameters[k];
    problem.lower.push_back(r.lower);
    problem.upper.push_back(r.upper);
    problem.start.push_back(std::clamp(nominal_values[k], r.lower, r.upper));
  }
  const size_t num_constraints = ConstraintValues(result.nominal, limits).size();
  problem.constraints.assign(num_constraints, optimization::ConstraintKind::kInequality);
  // The runs of the latest candidate for the best left with stopped runs (no constraints):
  // if it is still the best at the end, only those stopped runs run again.
  std::vector<SampleOutcome> candidate_runs;
  int candidate_index = -1;
  problem.evaluate = [&](const std::vector<double>& x, std::vector<double>* c) {
    const double limit = cap();
    std::vector<SampleOutcome> runs = evaluator.RunSamples(x, limit, threads);
    TuningEvaluation e = evaluator.Summarise(x, limit, runs, &cancelled);
    // A candidate for the best with runs stopped early: its objective is exact, but the
    // stopped runs' peaks and captures are not yet known. With constraints the peaks decide
    // its feasibility, so those runs run again now (stopping only lowers peaks: a shortened
    // evaluation over a limit stays over it). Without, they change only this history row,
    // and they run again at the end if it is still the best then.
    const bool candidate = !cancelled && e.stopped > 0 && e.objective < t_max &&
                           !(e.objective > best_capture) && Satisfies(e, limits);
    if (candidate && num_constraints > 0)
      e = evaluator.Complete(e, std::move(runs), t_max, threads, &cancelled);
    *c = ConstraintValues(e, limits);
    if (cancelled) return std::numeric_limits<double>::infinity();  // not a result
    e.index = static_cast<int>(result.history.size());
    if (candidate && num_constraints == 0) {
      candidate_runs = std::move(runs);
      candidate_index = e.index;
    }
    take_best(e);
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
  if (result.best.stopped > 0 && !cancelled) {
    // The optimiser's choice among shortened runs: its numbers from the full runs, in the
    // history too. Its own stopped runs run again if they were kept, else all of its runs
    // (a choice Satisfies did not take for a candidate: NLopt's feasibility tolerance).
    const int index = result.best.index;
    if (index >= 0 && index == candidate_index) {
      result.best = true_objective.Complete(result.best, std::move(candidate_runs), t_max,
                                            threads, &cancelled);
    } else {
      result.best = true_objective.Evaluate(result.best.values, t_max, threads, &cancelled);
    }
    result.best.index = index;
    if (index >= 0 && index < static_cast<int>(result.history.size()))
      result.history[static_cast<size_t>(index)] = result.best;
  }
  if (surrogate && !result.best.values.empty() && !cancelled)
    result.best_true = true_objective.Evaluate(result.best.values, t_max, threads, &cancelled);
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - true_objective.start)
          .count();
  return result;
}

std::vector<TuningEvaluation> EvaluateLandscape(const ScenarioDocument& scenario,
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
  if (const std::string e = o.Validate(scenario); !e.empty())
    throw std::invalid_argument("landscape: " + e);
  const std::vector<ScenarioDocument> samples = SampleDocuments(scenario, o);
  const double t_max = scenario.Build().run.t_max;
  Evaluator evaluator{&samples, &o, false, std::chrono::steady_clock::now(), {}};
  std::vector<TuningEvaluation> grid(count);
  std::atomic<bool> cancelled{false};
  // One grid point per task, its samples in series: the same slots for any thread count.
  studies::ParallelFor(count, ThreadCount(o.threads), [&](int64_t index) {
    std::vector<double> values(axes.size());
    int64_t rest = index;
    for (int k = static_cast<int>(axes.size()) - 1; k >= 0; --k) {
      const LandscapeAxis& a = axes[k];
      const int64_t i = rest % a.points;
      rest /= a.points;
      values[k] = a.points == 1 ? a.range.lower
                                : a.range.lower + (a.range.upper - a.range.lower) *
                                                      static_cast<double>(i) / (a.points - 1);
    }
    bool c = false;
    TuningEvaluation& e = grid[static_cast<size_t>(index)];
    Evaluator cell = evaluator;  // one per task: RunSamples keeps its last steps
    e = cell.Evaluate(values, t_max, 1, &c);
    e.index = static_cast<int>(index);
    if (c) cancelled = true;
  });
  if (cancelled) grid.clear();
  return grid;
}

}  // namespace recap::tuning
