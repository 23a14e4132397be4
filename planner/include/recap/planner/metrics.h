// The metrics of a run: one table of {name with its unit, unit, description, getter} over a
// RunResult. It is the only place a metric is named: summary.json (run_io.h), runs.csv
// (studies/runner.h), tune.json and history.csv (tuning/tuning_io.h) write these names, and
// the reports and the Python module read them (docs/simulation.md lists the table).
//
//   for (const Metric& m : RunMetrics()) row[m.name] = m.get(result);   // NaN: not defined
//   const double t_c = FindMetric(metric::kCaptureTime).get(result);
//
// Conventions (docs/simulation.md, "Missing values"): units are in the names (`_s`, `_N`,
// `_Nm`, `_deg`, `_deg_s`, `_m_s`, `_J`; none for counts and ratios); a value that is not
// defined (t_c of a run that did not capture) is NaN here, null in JSON and an empty cell in
// CSV; counts are integers in JSON.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "recap/planner/simulator.h"

namespace recap::planner {

// The names, for readers that pick one metric (reports, tuning, tests).
namespace metric {
inline constexpr const char* kCaptureTime = "capture_time_s";
inline constexpr const char* kEndTime = "end_time_s";
inline constexpr const char* kImpactsArm1 = "impacts_arm_1";
inline constexpr const char* kImpactsArm2 = "impacts_arm_2";
inline constexpr const char* kPhysicalImpacts = "physical_impacts";
inline constexpr const char* kPeakContactForce = "peak_contact_force_N";
inline constexpr const char* kPeakJointTorque = "peak_joint_torque_Nm";
inline constexpr const char* kPeakBaseAttitude = "peak_base_attitude_deg";
inline constexpr const char* kFinalTargetSpin = "final_target_spin_deg_s";
inline constexpr const char* kFinalRelativeSpeed = "final_relative_speed_m_s";
inline constexpr const char* kMomentumDriftLinear = "momentum_drift_linear";
inline constexpr const char* kMomentumDriftAngular = "momentum_drift_angular";
inline constexpr const char* kEnergyDissipated = "energy_dissipated_J";
inline constexpr const char* kMinSingularValue = "min_singular_value";
// Not metrics of one run, but named by the same rules wherever they are written.
inline constexpr const char* kWallTime = "wall_time_s";
inline constexpr const char* kOutcome = "outcome";
}  // namespace metric

struct Metric {
  std::string name;         // with its unit: "capture_time_s"
  std::string unit;         // "s", "N", "N m", "deg", "" (counts, ratios)
  std::string description;  // one line, for docs and report tables
  bool integer = false;     // a count: a JSON integer
  std::function<double(const RunResult&)> get;  // file units (degrees); NaN: not defined
};

// In the column order of runs.csv.
const std::vector<Metric>& RunMetrics();
// Throws std::invalid_argument for an unknown name.
const Metric& FindMetric(std::string_view name);
// Index of `name` in RunMetrics(); throws std::invalid_argument for an unknown name.
size_t MetricIndex(std::string_view name);
// Every metric's value, in RunMetrics() order.
std::vector<double> MetricValues(const RunResult& result);

}  // namespace recap::planner
