// The files of `recap tune`: tune.json and history.csv (landscape.csv for a grid), built here
// so that the CLI and the Python module (python/, docs/python.md) write the same content.
//
//   nlohmann::json j = TuneJson(doc.ToJson(), "scenarios/paper-simulation.toml", options,
//                               max_attitude_deg);
//   const TuningResult r = Tune(doc, options);
//   AddTuneResult(&j, r, options, max_attitude_deg, /*interrupted=*/false);
//   WriteFileAtomically(dir.Path("tune.json"), j.dump(2) + "\n");
//   WriteFileAtomically(dir.Path("history.csv"), TuningHistoryCsv(r.history, options.parameters));
//
// A grid (EvaluateLandscape) goes through AddLandscapeResult instead, and its rows through
// TuningHistoryCsv into landscape.csv.
//
// Names: a parameter is its scenario key (control.theta_h_deg) in every file; the metrics
// have the names of planner::RunMetrics() (capture_time_s, peak_contact_force_N, ...), the
// objective is objective_s. A value that is not defined is null in JSON and an empty cell in
// CSV; `captured` is a boolean (every sample captured), `captured_samples` of `samples` a count.
//
// Pitfall: the limit on the base attitude is echoed in degrees as the user gave it
// (`max_attitude_deg`, infinite for none). TuningConstraints holds radians, and degrees ->
// radians -> degrees does not round-trip (30 comes back as 30.000000000000004).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recap/tuning/tuning.h"

namespace recap::tuning {

// The names tuning adds to the run metrics' (for readers: reports, tests).
inline constexpr const char* kObjectiveColumn = "objective_s";   // what the optimiser saw
inline constexpr const char* kSurrogateColumn = "surrogate_s";   // Ipopt's, in tune.json
inline constexpr const char* kCapturedColumn = "captured";       // every sample captured
inline constexpr const char* kCapturedSamplesColumn = "captured_samples";
inline constexpr const char* kSamplesColumn = "samples";
inline constexpr const char* kStoppedSamplesColumn = "stopped_samples";  // shortened runs
inline constexpr const char* kRunLimitColumn = "run_limit_s";  // where they stopped
inline constexpr const char* kElapsedColumn = "elapsed_s";

// The metric columns of an evaluation, after the parameters: objective_s, capture_time_s,
// outcome, captured, captured_samples, samples, stopped_samples, run_limit_s,
// peak_contact_force_N, peak_joint_torque_Nm, peak_base_attitude_deg.
const std::vector<std::string>& EvaluationColumns();

// One evaluation: its parameter values by key, objective, t_c (null without capture),
// outcome, captured, peaks.
nlohmann::json TuningEvaluationJson(const TuningEvaluation& e,
                                    const std::vector<ParameterRange>& params);

// What tune.json holds before the search: the resolved scenario, the file it came from and
// the options (budget, tolerances, seeds, robust mode, bounds, constraints).
nlohmann::json TuneJson(const nlohmann::json& scenario_json, const std::string& scenario_file,
                        const TuningOptions& options, double max_attitude_deg);

// The result of Tune(): mode "optimize", algorithm, status ("interrupted" when cancelled),
// evaluations, best (the true objective at Ipopt's surrogate optimum), constraint values,
// nominal.
void AddTuneResult(nlohmann::json* tune_json, const TuningResult& result,
                   const TuningOptions& options, double max_attitude_deg, bool interrupted);

// The result of EvaluateLandscape(): mode "landscape", points, the best grid point.
void AddLandscapeResult(nlohmann::json* tune_json, const std::vector<TuningEvaluation>& grid,
                        const std::vector<ParameterRange>& params, double wall_time);

// history.csv / landscape.csv: index, one column per parameter (its scenario key), the
// EvaluationColumns(), elapsed_s.
std::string TuningHistoryCsv(const std::vector<TuningEvaluation>& rows,
                             const std::vector<ParameterRange>& params);

// What the user should know about a tuned point (tune.json's "warnings"): the servos at
// tau_max, a constraint within 1 % of its limit (each inactive when not finite; the attitude
// limit in degrees), a parameter on a bound of its box.
std::vector<std::string> TuningWarnings(const planner::Scenario& scenario, double max_force,
                                        double max_torque, double max_attitude_deg,
                                        const std::vector<ParameterRange>& params,
                                        const TuningEvaluation& point);
// The tuned point: the best evaluation, with the true run's numbers when the optimiser worked
// on a surrogate (Ipopt).
TuningEvaluation TunedPoint(const TuningResult& result);

// "control.theta_h_deg = 19.17 deg, control.k_h = 4.167": values with their keys and units.
std::string DescribeValues(const std::vector<double>& values,
                           const std::vector<ParameterRange>& params);

}  // namespace recap::tuning
