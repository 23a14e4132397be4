// The tables of a simulation: the run's summary (summary.json) and its impacts (events.csv).
#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "recap/common/output.h"
#include "recap/planner/metrics.h"
#include "simulate_section.h"

namespace recap::reports::internal::simulate {

namespace metric = planner::metric;

Table SummaryTable(const nlohmann::json& s, const std::string& name) {
  // Physics only: the run's wall time is bookkeeping (summary.json keeps it).
  Table t(name, "Outcome and metrics of the run (summary.json)",
          "Outcome and metrics of the run (\\texttt{summary.json})");
  t.AddColumn("quantity");
  t.AddColumn("value");
  t.AddColumn("unit");
  auto row = [&](const char* label, const char* latex, Cell value, const char* unit) {
    t.AddRow({Cell::Text(label, latex), value, Cell::Text(unit, LatexUnit(unit))});
  };
  row("outcome", "", Cell::Text(s.value("outcome", "?")), "");
  row("capture time t_c", "capture time $t_c$",
      Cell::Number(JsonNumber(s, metric::kCaptureTime), 3),
      "s");
  row("end time", "", Cell::Number(JsonNumber(s, metric::kEndTime), 3), "s");
  if (s.contains(metric::kImpactsArm1)) {
    row("impacts, arm 1", "", Cell::Int(s.value(metric::kImpactsArm1, 0)), "");
    row("impacts, arm 2", "", Cell::Int(s.value(metric::kImpactsArm2, 0)), "");
  }
  row("peak contact force", "",
      Cell::Number(JsonNumber(s, metric::kPeakContactForce), 3), "N");
  row("peak joint torque", "",
      Cell::Number(JsonNumber(s, metric::kPeakJointTorque), 3), "N m");
  row("peak base attitude", "",
      Cell::Number(JsonNumber(s, metric::kPeakBaseAttitude), 3), "deg");
  row("final target spin", "",
      Cell::Number(JsonNumber(s, metric::kFinalTargetSpin), 3), "deg/s");
  row("final relative speed", "", Cell::Number(JsonNumber(s, metric::kFinalRelativeSpeed), 5),
      "m/s");
  if (s.contains(metric::kMomentumDriftLinear)) {
    row("momentum drift, linear", "",
        Cell::Scientific(JsonNumber(s, metric::kMomentumDriftLinear), 2), "");
    row("momentum drift, angular", "",
        Cell::Scientific(JsonNumber(s, metric::kMomentumDriftAngular), 2), "");
  }
  row("energy dissipated", "", Cell::Number(JsonNumber(s, metric::kEnergyDissipated), 4), "J");
  return t;
}

Table ImpactTable(const CsvTable& ev, const std::string& name) {
  Table t(name,
          "Impacts: onset, release, peak force, impulses and the change of the target's "
          "spin and speed (events.csv)",
          "Impacts: onset and release, peak contact force $F_\\mathrm{max}$, normal and "
          "friction impulses $J_n$, $J_t$, the target's spin $\\omega_t$ before and after, and "
          "the change $\\Delta v$ of its speed (\\texttt{events.csv})");
  static const Quantity kCols[] = {
      {"impact", "impact", "", 0, "impact"},
      {"arm", "arm", "", 0, "arm"},
      {"onset_s", "onset", "s", 3, "onset"},
      {"release_s", "release", "s", 3, "release"},
      {"duration_s", "duration", "s", 3, "duration"},
      {"peak_force_N", "peak force", "N", 3, "$F_\\mathrm{max}$"},
      {"normal_impulse_Ns", "normal impulse", "N s", 4, "$J_n$"},
      {"friction_impulse_Ns", "friction impulse", "N s", 4, "$J_t$"},
      {"spin_before_deg_s", "spin before", "deg/s", 3, "$\\omega_t$ before"},
      {"spin_after_deg_s", "spin after", "deg/s", 3, "$\\omega_t$ after"},
      {"speed_change_m_s", "speed change", "m/s", 5, "$\\Delta v$"},
  };
  std::vector<int> idx;
  for (const Quantity& c : kCols) {
    if (ev.Has(c.key)) {
      t.AddColumn(c.label, c.unit, c.latex);
      idx.push_back(ev.Column(c.key));
    } else {
      idx.push_back(-1);
    }
  }
  for (size_t r = 0; r < ev.rows.size(); ++r) {
    std::vector<Cell> row;
    for (size_t c = 0; c < idx.size(); ++c) {
      if (idx[c] < 0) continue;
      const double v = ev.Number(r, idx[c]);
      row.push_back(kCols[c].decimals == 0 && std::isfinite(v)
                        ? Cell::Int(static_cast<long long>(std::llround(v)))
                        : Cell::Number(v, kCols[c].decimals));
    }
    t.AddRow(std::move(row));
  }
  return t;
}

}  // namespace recap::reports::internal::simulate
