#include "recap/planner/metrics.h"
#include "recap/common/units.h"

#include <stdexcept>

namespace recap::planner {
namespace {

using common::kRadToDeg;

std::vector<Metric> MakeMetrics() {
  using R = const RunResult&;
  return {
      {metric::kCaptureTime, "s", "capture time t_c (CAPTURED runs only)", false,
       [](R r) { return r.capture_time; }},
      {metric::kEndTime, "s", "time the run ended", false, [](R r) { return r.end_time; }},
      {metric::kImpactsArm1, "", "impacts of arm 1 (contacts the controller saw)", true,
       [](R r) { return static_cast<double>(r.impacts[0]); }},
      {metric::kImpactsArm2, "", "impacts of arm 2 (contacts the controller saw)", true,
       [](R r) { return static_cast<double>(r.impacts[1]); }},
      {metric::kPhysicalImpacts, "", "force-law contacts, grazes included (events.csv's rows)",
       true, [](R r) { return static_cast<double>(r.impact_log.size()); }},
      {metric::kPeakContactForce, "N", "peak contact force |F_P|", false,
       [](R r) { return r.peak_contact_force; }},
      {metric::kPeakJointTorque, "N m", "peak joint torque |tau_i|", false,
       [](R r) { return r.peak_joint_torque; }},
      {metric::kPeakBaseAttitude, "deg", "peak base attitude |theta_0|", false,
       [](R r) { return r.peak_base_attitude * kRadToDeg; }},
      {metric::kFinalTargetSpin, "deg/s", "target spin omega_t at the end", false,
       [](R r) { return r.final_target_spin * kRadToDeg; }},
      {metric::kFinalRelativeSpeed, "m/s", "target speed relative to the chaser's centre of "
       "mass at the end", false, [](R r) { return r.final_relative_speed; }},
      {metric::kMomentumDriftLinear, "", "relative drift of the total linear momentum "
       "(MODEL.md 6)", false, [](R r) { return r.momentum_drift_linear; }},
      {metric::kMomentumDriftAngular, "", "relative drift of the total angular momentum "
       "(MODEL.md 6)", false, [](R r) { return r.momentum_drift_angular; }},
      {metric::kEnergyDissipated, "J", "energy dissipated by the contacts", false,
       [](R r) { return r.energy_dissipated; }},
      {metric::kMinSingularValue, "", "smallest singular value of J_g seen (NaN: none)", false,
       [](R r) { return r.min_singular_value; }},
  };
}

}  // namespace

const std::vector<Metric>& RunMetrics() {
  static const std::vector<Metric> metrics = MakeMetrics();
  return metrics;
}

size_t MetricIndex(std::string_view name) {
  const std::vector<Metric>& m = RunMetrics();
  for (size_t i = 0; i < m.size(); ++i)
    if (m[i].name == name) return i;
  throw std::invalid_argument("no run metric " + std::string(name));
}

const Metric& FindMetric(std::string_view name) { return RunMetrics()[MetricIndex(name)]; }

std::vector<double> MetricValues(const RunResult& result) {
  std::vector<double> values;
  values.reserve(RunMetrics().size());
  for (const Metric& m : RunMetrics()) values.push_back(m.get(result));
  return values;
}

}  // namespace recap::planner
