// The files of `recap estimate`: estimate.json (everything), estimate.csv and estimate.md
// (the table: parameter, value, sd, truth, error %) and residuals.csv (every fitted pose). A
// parameter the log cannot identify shows "not identifiable (reason)" instead of a number.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "recap/estimation/estimator.h"

namespace recap::estimation {

nlohmann::json EstimateJson(const EstimationResult& result, const ObservationLog& log,
                            const EstimationOptions& options);
std::string EstimateCsv(const EstimationResult& result);
// "friction/inertia" (a ratio) or "mass*inertia" (a product).
std::string CombinationName(const DeterminedCombination& d);
std::string EstimateMarkdown(const EstimationResult& result);
// residuals.csv: t_s, residual_x, residual_y, residual_theta (predicted minus observed, in
// sigma units, before the robust loss); the windows' spans are in estimate.json.
std::string ResidualsCsv(const EstimationResult& result);

}  // namespace recap::estimation
