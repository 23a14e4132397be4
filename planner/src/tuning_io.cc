#include "recap/planner/tuning_io.h"

#include <fmt/format.h>

#include <cmath>
#include <iterator>

#include "recap/common/format.h"

namespace recap::planner {

using common::FormatNumber;
namespace {

nlohmann::json TimeOrNull(double t) { return std::isfinite(t) ? nlohmann::json(t) : nullptr; }

}  // namespace

std::string HistoryColumnName(TuningParameter p) {
  switch (p) {
    case TuningParameter::kThetaP: return "theta_p_deg";
    case TuningParameter::kThetaH: return "theta_h_deg";
    case TuningParameter::kKh: return "k_h";
    case TuningParameter::kApproachSpeed: return "approach_speed_m_s";
  }
  return "?";
}

nlohmann::json TuningEvaluationJson(const TuningEvaluation& e,
                                    const std::vector<ParameterRange>& params) {
  nlohmann::json j;
  nlohmann::json values = nlohmann::json::object();
  for (size_t i = 0; i < params.size() && i < e.values.size(); ++i)
    values[ToString(params[i].parameter)] = e.values[i];
  j["parameters"] = values;
  j["objective"] = e.objective;
  j["capture_time"] = TimeOrNull(e.capture_time);
  j["outcome"] = e.outcome;
  j["captured"] = e.captured;
  j["samples"] = e.samples;
  j["peak_contact_force"] = e.peak_contact_force;
  j["peak_joint_torque"] = e.peak_joint_torque;
  j["peak_base_attitude_deg"] = e.peak_base_attitude * 180 / M_PI;
  return j;
}

nlohmann::json TuneJson(const nlohmann::json& scenario_json, const std::string& scenario_file,
                        const TuningOptions& t, double max_attitude_deg) {
  nlohmann::json summary;
  summary["scenario"] = scenario_json;
  summary["scenario_file"] = scenario_file;
  const optimization::OptimizerOptions& o = t.optimizer;
  const TargetSpread& spread = t.robust.spread;
  nlohmann::json options_json = {
      {"algorithm", o.algorithm}, {"max_evaluations", o.max_evaluations},
      {"xtol_rel", o.xtol_rel}, {"ftol_rel", o.ftol_rel}, {"global_fraction", o.global_fraction},
      {"fd_step", o.fd_step}, {"seed", o.seed}, {"shorten_runs", t.shorten_runs},
      {"robust", {{"samples", t.robust.samples},
                  {"spread", {{"mass", spread.mass},
                              {"inertia", spread.inertia},
                              {"friction", spread.friction},
                              {"spin", spread.spin},
                              {"offset", spread.offset}}},
                  {"statistic", t.robust.quantile > 0
                                    ? fmt::format("quantile {}", t.robust.quantile)
                                    : std::string("mean")},
                  {"seed", t.robust.seed}}}};
  nlohmann::json bounds = nlohmann::json::object();
  for (const ParameterRange& r : t.parameters) bounds[ToString(r.parameter)] = {r.lower, r.upper};
  options_json["bounds"] = bounds;
  nlohmann::json limits = nlohmann::json::object();
  const TuningConstraints& c = t.constraints;
  if (std::isfinite(c.max_contact_force)) limits["max_contact_force"] = c.max_contact_force;
  if (std::isfinite(c.max_joint_torque)) limits["max_joint_torque"] = c.max_joint_torque;
  if (std::isfinite(max_attitude_deg)) limits["max_base_attitude_deg"] = max_attitude_deg;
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
  summary["wall_time"] = r.wall_time;
  summary["feasible"] = r.feasible;
  summary["best"] = TuningEvaluationJson(r.best, t.parameters);
  if (r.best_true) {
    summary["best"]["surrogate"] = r.best.objective;
    summary["best"]["objective"] = r.best_true->objective;
    summary["best"]["capture_time"] = TimeOrNull(r.best_true->capture_time);
    summary["best"]["outcome"] = r.best_true->outcome;
    summary["best"]["peak_contact_force"] = r.best_true->peak_contact_force;
    summary["best"]["peak_joint_torque"] = r.best_true->peak_joint_torque;
    summary["best"]["peak_base_attitude_deg"] = r.best_true->peak_base_attitude * 180 / M_PI;
  }
  nlohmann::json constraint_values = nlohmann::json::object();
  const TuningEvaluation& shown = r.best_true ? *r.best_true : r.best;
  const TuningConstraints& c = t.constraints;
  if (std::isfinite(c.max_contact_force))
    constraint_values["peak_contact_force"] = {{"value", shown.peak_contact_force},
                                               {"limit", c.max_contact_force}};
  if (std::isfinite(c.max_joint_torque))
    constraint_values["peak_joint_torque"] = {{"value", shown.peak_joint_torque},
                                              {"limit", c.max_joint_torque}};
  if (std::isfinite(max_attitude_deg))
    constraint_values["peak_base_attitude_deg"] = {
        {"value", shown.peak_base_attitude * 180 / M_PI}, {"limit", max_attitude_deg}};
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
  summary["wall_time"] = wall_time;
}

std::string TuningHistoryCsv(const std::vector<TuningEvaluation>& rows,
                             const std::vector<ParameterRange>& params) {
  fmt::memory_buffer csv;
  fmt::format_to(std::back_inserter(csv), "index");
  for (const ParameterRange& p : params)
    fmt::format_to(std::back_inserter(csv), ",{}", HistoryColumnName(p.parameter));
  fmt::format_to(std::back_inserter(csv),
                 ",objective,capture_time,outcome,peak_contact_force,peak_joint_torque,"
                 "peak_base_attitude_deg,elapsed_s\n");
  for (const TuningEvaluation& e : rows) {
    fmt::format_to(std::back_inserter(csv), "{}", e.index);
    for (double v : e.values) fmt::format_to(std::back_inserter(csv), ",{}", FormatNumber(v));
    fmt::format_to(std::back_inserter(csv), ",{},{},{},{},{},{},{}\n", FormatNumber(e.objective),
                   std::isfinite(e.capture_time) ? FormatNumber(e.capture_time) : std::string(),
                   e.outcome, FormatNumber(e.peak_contact_force),
                   FormatNumber(e.peak_joint_torque),
                   FormatNumber(e.peak_base_attitude * 180 / M_PI), FormatNumber(e.elapsed));
  }
  return fmt::to_string(csv);
}

// What the user should know about the tuned point: an actuator or constraint limit that is
// active, a parameter on a bound of the search box.
std::vector<std::string> TuningWarnings(const Scenario& scenario, double max_force,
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
  active(point.peak_base_attitude * 180 / M_PI, max_attitude_deg, "peak base attitude",
         "deg", "--max-attitude-deg");
  for (size_t i = 0; i < params.size() && i < point.values.size(); ++i) {
    const ParameterRange& r = params[i];
    const double tol = 1e-3 * (r.upper - r.lower), v = point.values[i];
    const bool lower = v <= r.lower + tol, upper = v >= r.upper - tol;
    if (!lower && !upper) continue;
    const std::string name = ToString(r.parameter);
    w.push_back(fmt::format(
        "{} = {} sits on the {} bound of its box [{}, {}]: the optimum may lie outside it "
        "(widen it with --bounds {}=LOW:HIGH)",
        name, FormatNumber(v), lower ? "lower" : "upper", FormatNumber(r.lower),
        FormatNumber(r.upper), name));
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

}  // namespace recap::planner
