#include "recap/tuning/tuning_io.h"

#include <fmt/format.h>

#include <cmath>
#include <iterator>

#include "recap/common/format.h"
#include "recap/common/units.h"
#include "recap/planner/metrics.h"

namespace recap::tuning {
namespace {

using common::FormatNumber;
namespace metric = planner::metric;

constexpr const char* kObjective = kObjectiveColumn;
constexpr const char* kCaptured = kCapturedColumn;
constexpr const char* kCapturedSamples = kCapturedSamplesColumn;
constexpr const char* kSamples = kSamplesColumn;
constexpr const char* kStoppedSamples = kStoppedSamplesColumn;
constexpr const char* kRunLimit = kRunLimitColumn;
constexpr const char* kElapsed = kElapsedColumn;

nlohmann::json NumberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }
std::string CellOf(double v) { return std::isfinite(v) ? FormatNumber(v) : std::string(); }

// As summary.json and runs.csv convert it (planner/src/metrics.cc).
double AttitudeDeg(const TuningEvaluation& e) { return e.peak_base_attitude * common::kRadToDeg; }
bool AllCaptured(const TuningEvaluation& e) { return e.samples > 0 && e.captured == e.samples; }

// The run metrics of an evaluation (worst or mean over its samples, tuning.h), by the names
// of planner::RunMetrics().
struct EvaluationMetric {
  const char* name;
  double (*get)(const TuningEvaluation&);
};
const EvaluationMetric kRunMetrics[] = {
    {metric::kCaptureTime, [](const TuningEvaluation& e) { return e.capture_time; }},
    {metric::kPeakContactForce, [](const TuningEvaluation& e) { return e.peak_contact_force; }},
    {metric::kPeakJointTorque, [](const TuningEvaluation& e) { return e.peak_joint_torque; }},
    {metric::kPeakBaseAttitude, AttitudeDeg}};

// The limit of a constraint as an option name: max_ + the metric's name.
std::string LimitName(const char* metric_name) { return std::string("max_") + metric_name; }

}  // namespace

const std::vector<std::string>& EvaluationColumns() {
  static const std::vector<std::string> columns = {
      kObjective,        metric::kCaptureTime,      metric::kOutcome,
      kCaptured,         kCapturedSamples,          kSamples,
      kStoppedSamples,   kRunLimit,
      metric::kPeakContactForce, metric::kPeakJointTorque, metric::kPeakBaseAttitude};
  return columns;
}

nlohmann::json TuningEvaluationJson(const TuningEvaluation& e,
                                    const std::vector<ParameterRange>& params) {
  nlohmann::json j;
  nlohmann::json values = nlohmann::json::object();
  for (size_t i = 0; i < params.size() && i < e.values.size(); ++i)
    values[params[i].key] = e.values[i];
  j["parameters"] = values;
  j[kObjective] = NumberOrNull(e.objective);
  j[metric::kOutcome] = e.outcome;
  j[kCaptured] = AllCaptured(e);
  j[kCapturedSamples] = e.captured;
  j[kSamples] = e.samples;
  j[kStoppedSamples] = e.stopped;
  j[kRunLimit] = NumberOrNull(e.run_limit);
  for (const EvaluationMetric& m : kRunMetrics)
    j[planner::FindMetric(m.name).name] = NumberOrNull(m.get(e));
  return j;
}

nlohmann::json TuneJson(const nlohmann::json& scenario_json, const std::string& scenario_file,
                        const TuningOptions& t, double max_attitude_deg) {
  nlohmann::json summary;
  summary["scenario"] = scenario_json;
  summary["scenario_file"] = scenario_file;
  const optimization::OptimizerOptions& o = t.optimizer;
  nlohmann::json robust = {
      {"samples", t.robust.study ? t.SampleCount() : 0},
      {"statistic", t.robust.quantile > 0 ? fmt::format("quantile {}", t.robust.quantile)
                                          : std::string("mean")},
      {"study", nullptr},
      {"seed", nullptr},
      {"distributions", nlohmann::json::array()}};
  if (t.robust.study) {
    const studies::Study& s = *t.robust.study;
    robust["study"] = s.source_name();
    robust["seed"] = s.seed();
    for (const studies::Distribution& d : s.distributions())
      robust["distributions"].push_back({{"key", d.key}, {"distribution", d.Describe()}});
  }
  nlohmann::json options_json = {
      {"algorithm", o.algorithm}, {"max_evaluations", o.max_evaluations},
      {"xtol_rel", o.xtol_rel}, {"ftol_rel", o.ftol_rel}, {"global_fraction", o.global_fraction},
      {"fd_step", o.fd_step}, {"seed", o.seed}, {"shorten_runs", t.shorten_runs},
      {"robust", robust}};
  nlohmann::json bounds = nlohmann::json::object();
  for (const ParameterRange& r : t.parameters) bounds[r.key] = {r.lower, r.upper};
  options_json["bounds"] = bounds;
  nlohmann::json limits = nlohmann::json::object();
  const TuningConstraints& c = t.constraints;
  if (std::isfinite(c.max_contact_force))
    limits[LimitName(metric::kPeakContactForce)] = c.max_contact_force;
  if (std::isfinite(c.max_joint_torque))
    limits[LimitName(metric::kPeakJointTorque)] = c.max_joint_torque;
  if (std::isfinite(max_attitude_deg))
    limits[LimitName(metric::kPeakBaseAttitude)] = max_attitude_deg;
  options_json["constraints"] = limits;
  summary["options"] = options_json;
  return summary;
}

void AddTuneResult(nlohmann::json* tune_json, const TuningResult& r, const TuningOptions& t,
                   double max_attitude_deg, bool interrupted) {
  nlohmann::json& summary = *tune_json;
  summary["mode"] = "optimize";
  summary["algorithm"] = r.optimizer.algorithm;
  summary["status"] = interrupted ? "interrupted" : r.optimizer.status;
  summary["evaluations"] = r.history.size();
  summary[metric::kWallTime] = r.wall_time;
  summary["feasible"] = r.feasible;
  summary["best"] = TuningEvaluationJson(r.best, t.parameters);
  if (r.best_true) {
    // The true run at the surrogate's optimum; the surrogate beside it.
    nlohmann::json best = TuningEvaluationJson(*r.best_true, t.parameters);
    best["parameters"] = summary["best"]["parameters"];
    best[kSurrogateColumn] = r.best.objective;
    summary["best"] = best;
  }
  nlohmann::json constraint_values = nlohmann::json::object();
  const TuningEvaluation& shown = r.best_true ? *r.best_true : r.best;
  const TuningConstraints& c = t.constraints;
  if (std::isfinite(c.max_contact_force))
    constraint_values[metric::kPeakContactForce] = {{"value", shown.peak_contact_force},
                                                    {"limit", c.max_contact_force}};
  if (std::isfinite(c.max_joint_torque))
    constraint_values[metric::kPeakJointTorque] = {{"value", shown.peak_joint_torque},
                                                   {"limit", c.max_joint_torque}};
  if (std::isfinite(max_attitude_deg))
    constraint_values[metric::kPeakBaseAttitude] = {{"value", AttitudeDeg(shown)},
                                                    {"limit", max_attitude_deg}};
  summary["constraints"] = constraint_values;
  summary["nominal"] = TuningEvaluationJson(r.nominal, t.parameters);
}

void AddLandscapeResult(nlohmann::json* tune_json, const std::vector<TuningEvaluation>& grid,
                        const std::vector<ParameterRange>& params, double wall_time) {
  nlohmann::json& summary = *tune_json;
  summary["mode"] = "landscape";
  summary["points"] = grid.size();
  if (!grid.empty()) {
    const TuningEvaluation* best = &grid.front();
    for (const TuningEvaluation& e : grid)
      if (e.objective < best->objective) best = &e;
    summary["best"] = TuningEvaluationJson(*best, params);
  }
  summary[metric::kWallTime] = wall_time;
}

std::string TuningHistoryCsv(const std::vector<TuningEvaluation>& rows,
                             const std::vector<ParameterRange>& params) {
  fmt::memory_buffer csv;
  fmt::format_to(std::back_inserter(csv), "index");
  for (const ParameterRange& p : params) fmt::format_to(std::back_inserter(csv), ",{}", p.key);
  for (const std::string& c : EvaluationColumns())
    fmt::format_to(std::back_inserter(csv), ",{}", c);
  fmt::format_to(std::back_inserter(csv), ",{}\n", kElapsed);
  for (const TuningEvaluation& e : rows) {
    fmt::format_to(std::back_inserter(csv), "{}", e.index);
    for (double v : e.values) fmt::format_to(std::back_inserter(csv), ",{}", CellOf(v));
    // In EvaluationColumns() order.
    fmt::format_to(std::back_inserter(csv), ",{},{},{},{},{},{},{},{},{},{},{},{}\n",
                   CellOf(e.objective), CellOf(e.capture_time), e.outcome,
                   AllCaptured(e) ? "true" : "false", e.captured, e.samples, e.stopped,
                   CellOf(e.run_limit),
                   CellOf(e.peak_contact_force), CellOf(e.peak_joint_torque),
                   CellOf(AttitudeDeg(e)), CellOf(e.elapsed));
  }
  return fmt::to_string(csv);
}

// What the user should know about the tuned point: an actuator or constraint limit that is
// active, a parameter on a bound of the search box.
std::vector<std::string> TuningWarnings(const planner::Scenario& scenario, double max_force,
                                        double max_torque, double max_attitude_deg,
                                        const std::vector<ParameterRange>& params,
                                        const TuningEvaluation& point) {
  std::vector<std::string> w;
  const double tau_max = scenario.control.tau_max;
  if (point.peak_joint_torque >= tau_max * (1 - 1e-6)) {
    w.push_back(fmt::format(
        "the tuned point saturates the joint servos: its peak joint torque {:.3f} N m is "
        "chaser.servo.tau_max = {} N m (the commanded torque was clipped)",
        point.peak_joint_torque, FormatNumber(tau_max)));
  }
  auto active = [&](double value, double limit, const std::string& what, const char* unit,
                    const char* option) {
    if (std::isfinite(limit) && value >= 0.99 * limit) {
      w.push_back(fmt::format("constraint {} {} is active: the tuned point's {} is {:.4g} {} "
                              "(within 1 % of the limit)",
                              option, FormatNumber(limit), what, value, unit));
    }
  };
  active(point.peak_contact_force, max_force, "peak contact force", "N", "--max-force");
  active(point.peak_joint_torque, max_torque, "peak joint torque", "N m", "--max-torque");
  active(AttitudeDeg(point), max_attitude_deg, "peak base attitude", "deg",
         "--max-attitude-deg");
  for (size_t i = 0; i < params.size() && i < point.values.size(); ++i) {
    const ParameterRange& r = params[i];
    const double tol = 1e-3 * (r.upper - r.lower), v = point.values[i];
    const bool lower = v <= r.lower + tol, upper = v >= r.upper - tol;
    if (!lower && !upper) continue;
    w.push_back(fmt::format(
        "{} = {} sits on the {} bound of its box [{}, {}]: the optimum may lie outside it "
        "(widen it with --bounds {}=LOW:HIGH)",
        r.key, FormatNumber(v), lower ? "lower" : "upper", FormatNumber(r.lower),
        FormatNumber(r.upper), r.key));
  }
  return w;
}

TuningEvaluation TunedPoint(const TuningResult& r) {
  TuningEvaluation tuned = r.best;  // the point, with the true run's numbers (Ipopt)
  if (r.best_true) {
    const std::vector<double> values = tuned.values;
    tuned = *r.best_true;
    tuned.values = values;
  }
  return tuned;
}

std::string DescribeValues(const std::vector<double>& values,
                           const std::vector<ParameterRange>& params) {
  std::string s;
  for (size_t i = 0; i < values.size() && i < params.size(); ++i)
    s += fmt::format("{}{} = {:.4g}", i ? ", " : "", params[i].key, values[i]);
  return s;
}

}  // namespace recap::tuning
