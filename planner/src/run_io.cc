#include "recap/planner/run_io.h"

#include <fmt/format.h>

#include <cmath>

#include "recap/common/format.h"
#include "recap/common/units.h"
#include "recap/common/version.h"
#include "recap/planner/metrics.h"

namespace recap::planner {

using common::kRadToDeg;
namespace {

// A JSON number, or null for NaN/inf (JSON has no NaN).
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

// A missing value (NaN, inf) is an empty cell (metrics.h).
void Append(std::string& row, double v) {
  if (!row.empty()) row += ',';
  if (std::isfinite(v)) common::AppendNumber(row, v);
}
void Append(std::string& row, const std::string& v) {
  if (!row.empty()) row += ',';
  row += v;
}

// A row of a CSV file: cells formatted as Append does.
struct CsvRow final : RowSink {
  std::string text;
  void Number(double v) override { Append(text, v); }
  void Integer(int64_t v) override { Append(text, std::to_string(v)); }
  void Text(const std::string& v) override { Append(text, v); }
};

}  // namespace

std::vector<std::string> TimeseriesColumns(const Scenario& s) {
  std::vector<std::string> columns = {
      "t_s", "phase", "tracking_arm", "at_event",
      "base_x_m", "base_y_m", "base_attitude_deg", "base_vx_m_s", "base_vy_m_s", "base_rate_deg_s",
      "target_x_m", "target_y_m", "target_attitude_deg", "target_vx_m_s", "target_vy_m_s",
      "target_spin_deg_s",
      "force_x_N", "force_y_N", "torque_Nm",
      "penetration_1_m", "penetration_2_m", "normal_force_1_N", "normal_force_2_N",
      "friction_force_1_N", "friction_force_2_N", "contact_1", "contact_2",
      "tip_1_x_m", "tip_1_y_m", "tip_2_x_m", "tip_2_y_m",
      "chaser_px_Ns", "chaser_py_Ns", "target_px_Ns", "target_py_Ns", "total_px_Ns", "total_py_Ns",
      "chaser_L_Nms", "target_L_Nms", "total_L_Nms",
      "kinetic_energy_J", "contact_potential_J", "energy_dissipated_J", "actuator_work_J",
      "min_singular_value"};
  const dynamics::Robot& robot = s.model.robot;
  for (int k = 0; k < dynamics::kNumArms; ++k)
    for (int j = 0; j < robot.NumLinks(k); ++j)
      columns.push_back(fmt::format("joint_{}_{}_deg", k + 1, j + 1));
  for (int k = 0; k < dynamics::kNumArms; ++k)
    for (int j = 0; j < robot.NumLinks(k); ++j)
      columns.push_back(fmt::format("torque_{}_{}_Nm", k + 1, j + 1));
  return columns;
}

void TimeseriesRow(const Sample& p, RowSink& row) {
  row.Number(p.t);
  row.Text(ToString(p.phase));
  row.Integer(p.tracking_arm < 0 ? 0 : p.tracking_arm + 1);
  row.Integer(p.at_event ? 1 : 0);
  row.Number(p.base.x());
  row.Number(p.base.y());
  row.Number(p.base.z() * kRadToDeg);
  row.Number(p.base_velocity.x());
  row.Number(p.base_velocity.y());
  row.Number(p.base_velocity.z() * kRadToDeg);
  row.Number(p.target.x());
  row.Number(p.target.y());
  row.Number(p.target.z() * kRadToDeg);
  row.Number(p.target_velocity.x());
  row.Number(p.target_velocity.y());
  row.Number(p.target_rate * kRadToDeg);
  row.Number(p.force_on_target.x());
  row.Number(p.force_on_target.y());
  row.Number(p.torque_on_target);
  for (int k = 0; k < 2; ++k) row.Number(p.penetration[k]);
  for (int k = 0; k < 2; ++k) row.Number(p.normal_force[k]);
  for (int k = 0; k < 2; ++k) row.Number(p.friction_force[k]);
  for (int k = 0; k < 2; ++k) row.Integer(p.force_contact[k] ? 1 : 0);
  for (int k = 0; k < 2; ++k) {
    row.Number(p.tip[k].x());
    row.Number(p.tip[k].y());
  }
  row.Number(p.chaser_momentum.x());
  row.Number(p.chaser_momentum.y());
  row.Number(p.target_momentum.x());
  row.Number(p.target_momentum.y());
  row.Number(p.total_momentum.x());
  row.Number(p.total_momentum.y());
  row.Number(p.chaser_angular_momentum);
  row.Number(p.target_angular_momentum);
  row.Number(p.total_angular_momentum);
  row.Number(p.kinetic_energy);
  row.Number(p.contact_potential);
  row.Number(p.energy_dissipated);
  row.Number(p.actuator_work);
  row.Number(p.min_singular_value);
  for (Eigen::Index i = 0; i < p.joints.size(); ++i) row.Number(p.joints(i) * kRadToDeg);
  for (Eigen::Index i = 0; i < p.torques.size(); ++i) row.Number(p.torques(i));
}

std::string TimeseriesCsv(const RunResult& r, const Scenario& s) {
  std::string out;
  for (const std::string& column : TimeseriesColumns(s)) Append(out, column);
  out += '\n';
  CsvRow row;
  for (const Sample& p : r.samples) {
    row.text.clear();
    TimeseriesRow(p, row);
    out += row.text;
    out += '\n';
  }
  return out;
}

std::string EventsCsv(const RunResult& r) {
  std::string out =
      "impact,arm,seen_by_controller,onset_s,controller_onset_s,release_s,duration_s,"
      "peak_force_N,normal_impulse_Ns,"
      "friction_impulse_Ns,spin_before_deg_s,spin_after_deg_s,spin_change_deg_s,"
      "vx_before_m_s,vy_before_m_s,vx_after_m_s,vy_after_m_s,speed_change_m_s\n";
  std::string row;
  int index = 0;
  for (const ImpactRecord& e : r.impact_log) {
    row.clear();
    Append(row, std::to_string(++index));
    Append(row, std::to_string(e.arm + 1));
    Append(row, e.SeenByController() ? "true" : "false");
    Append(row, e.onset);
    Append(row, e.controller_onset);
    Append(row, e.release);
    Append(row, e.release - e.onset);
    Append(row, e.peak_force);
    Append(row, e.normal_impulse);
    Append(row, e.friction_impulse);
    Append(row, e.spin_before * kRadToDeg);
    Append(row, e.spin_after * kRadToDeg);
    Append(row, (e.spin_after - e.spin_before) * kRadToDeg);
    Append(row, e.velocity_before.x());
    Append(row, e.velocity_before.y());
    Append(row, e.velocity_after.x());
    Append(row, e.velocity_after.y());
    Append(row, e.velocity_after.norm() - e.velocity_before.norm());
    out += row;
    out += '\n';
  }
  return out;
}

namespace {
std::vector<int> ArmSequence(const RunResult& r, bool seen_only) {
  std::vector<int> seq;
  for (const ImpactRecord& e : r.impact_log) {
    if (seen_only && !e.SeenByController()) continue;
    seq.push_back(e.arm + 1);
  }
  return seq;
}
std::string Joined(const std::vector<int>& seq) {
  std::string s;
  for (int arm : seq) {
    if (!s.empty()) s += ',';
    s += std::to_string(arm);
  }
  return s;
}
}  // namespace

std::vector<int> ImpactArms(const RunResult& r) { return ArmSequence(r, true); }
std::vector<int> ContactArms(const RunResult& r) { return ArmSequence(r, false); }
std::string ImpactSequence(const RunResult& r) { return Joined(ImpactArms(r)); }
std::string ContactSequence(const RunResult& r) { return Joined(ContactArms(r)); }

nlohmann::json MetricsJson(const RunResult& r) {
  nlohmann::json j;
  j[metric::kOutcome] = ToString(r.outcome);
  j["message"] = r.message;
  for (const Metric& m : RunMetrics()) {
    const double v = m.get(r);
    j[m.name] = m.integer ? nlohmann::json(static_cast<int64_t>(v)) : Number(v);
  }
  j["impact_sequence"] = ImpactArms(r);
  j["contact_sequence"] = ContactArms(r);
  const auto& s = r.stats;
  j["integrator"] = {{"rtol", r.rtol},
                     {"atol", r.atol},
                     {"steps", s.steps},
                     {"rhs_evaluations", s.rhs_evaluations},
                     {"jacobian_evaluations", s.jacobian_evaluations},
                     {"error_test_failures", s.error_test_failures},
                     {"newton_failures", s.newton_failures},
                     {"event_evaluations", s.event_evaluations},
                     {"restarts", s.restarts}};
  return j;
}

nlohmann::json ErrorEstimateJson(const ErrorEstimate& e) {
  return {{"reference_rtol", e.reference_rtol},
          {"reference_atol", e.reference_atol},
          {"same_outcome", e.same_outcome},
          {"reference_outcome", ToString(e.reference_outcome)},
          {"same_impacts", e.same_impacts},
          {"capture_time_s", Number(e.capture_time)},
          {"reference_capture_time_s", Number(e.reference_capture_time)},
          {"onsets_s", Number(e.onsets)}};
}

nlohmann::json SummaryJson(const RunResult& r, const nlohmann::json& scenario_json) {
  nlohmann::json j = MetricsJson(r);
  j[metric::kWallTime] = r.wall_time;
  j["recap_version"] = common::RecapVersion();
  j["scenario"] = scenario_json;
  return j;
}

std::string HumanSummary(const RunResult& r) {
  std::string s = fmt::format("outcome: {}", ToString(r.outcome));
  if (r.outcome == Outcome::kCaptured) s += fmt::format(" at t_c = {:.3f} s", r.capture_time);
  if (r.outcome == Outcome::kFault || r.outcome == Outcome::kEscaped) s += " (" + r.message + ")";
  s += fmt::format("\nend time: {:.3f} s\n", r.end_time);
  // The whole sequence is in summary.json and events.csv; a chattering contact makes it
  // thousands long, so the terminal gets its start.
  std::string sequence = ImpactSequence(r);
  const size_t seen = static_cast<size_t>(r.impacts[0] + r.impacts[1]);
  constexpr size_t kShown = 24;
  if (seen > kShown) {
    sequence = fmt::format("{},... ({} in all)", sequence.substr(0, 2 * kShown - 1), seen);
  }
  s += fmt::format("impacts (seen by the controller): arm 1 {}, arm 2 {}; sequence {}\n",
                   r.impacts[0], r.impacts[1], sequence);
  if (r.impact_log.size() > seen) {
    s += fmt::format("force-law contacts: {}, of which {} grazes the controller did not see "
                     "(events.csv)\n",
                     r.impact_log.size(), r.impact_log.size() - seen);
  }
  s += fmt::format(
      "peak contact force {:.3g} N, peak joint torque {:.3g} N m, final spin {:.3g} deg/s\n",
      r.peak_contact_force, r.peak_joint_torque, r.final_target_spin * kRadToDeg);
  s += fmt::format("momentum drift: linear {:.2e}, angular {:.2e}; energy dissipated {:.4g} J\n",
                   r.momentum_drift_linear, r.momentum_drift_angular, r.energy_dissipated);
  s += fmt::format("integrator: {} steps, {} rhs evaluations; wall time {:.1f} ms\n", r.stats.steps,
                   r.stats.rhs_evaluations, r.wall_time * 1e3);
  return s;
}

}  // namespace recap::planner
