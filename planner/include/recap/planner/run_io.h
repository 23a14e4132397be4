// The files of `recap simulate`: timeseries.csv, events.csv and summary.json.
// Column names carry their units (metrics.h, docs/simulation.md); a missing value is an
// empty CSV cell and JSON null. Every file loads straight into
// pandas (read_csv), MATLAB (readtable) or a spreadsheet.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recap/planner/simulator.h"

namespace recap::planner {

std::string TimeseriesCsv(const RunResult& result, const Scenario& scenario);

// The cells of one row as typed values, in column order: what TimeseriesCsv formats, and
// what the Python module (python/) stores in numpy arrays without going through text.
class RowSink {
 public:
  virtual ~RowSink() = default;
  virtual void Number(double v) = 0;  // an empty cell in CSV when not finite
  virtual void Integer(int64_t v) = 0;
  virtual void Text(const std::string& v) = 0;
};
// timeseries.csv's column names (units in them) and one sample's row.
std::vector<std::string> TimeseriesColumns(const Scenario& scenario);
void TimeseriesRow(const Sample& sample, RowSink& row);
std::string EventsCsv(const RunResult& result);
// Outcome and metrics; `scenario_json` is the resolved scenario (ScenarioDocument::ToJson).
nlohmann::json SummaryJson(const RunResult& result, const nlohmann::json& scenario_json);
// The metrics alone (no scenario, no wall time): outcome, message, every metric of
// RunMetrics() (metrics.h) by its name (null when not defined, counts as integers),
// impact_sequence and contact_sequence (arrays of arms), integrator statistics. What studies
// and tests compare.
nlohmann::json MetricsJson(const RunResult& result);
// summary.json's "error_estimate" block (recap simulate --error-estimate).
nlohmann::json ErrorEstimateJson(const ErrorEstimate& e);
// A few human lines: outcome, t_c, impacts, drift, wall time.
std::string HumanSummary(const RunResult& result);
// The arms (1-based) of the impacts, the contacts the controller saw (its contact onsets), in
// order: it agrees with RunResult::impacts. summary.json's impact_sequence.
std::vector<int> ImpactArms(const RunResult& result);
// The same for every force-law contact (events.csv's rows), grazes included.
std::vector<int> ContactArms(const RunResult& result);
// The same as text, "2,1,2,1,...", for people.
std::string ImpactSequence(const RunResult& result);
std::string ContactSequence(const RunResult& result);

}  // namespace recap::planner
