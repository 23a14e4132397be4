// The files of `recap estimate`: estimate.json (everything), estimate.csv and estimate.md
// (the table: parameter, value, sd, truth, error %). A parameter the log cannot identify
// shows "not identifiable (reason)" instead of a number.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "recap/estimation/estimator.h"

namespace recap::estimation {

nlohmann::json EstimateJson(const EstimationResult& result, const ObservationLog& log,
                            const EstimationOptions& options);
std::string EstimateCsv(const EstimationResult& result);
std::string EstimateMarkdown(const EstimationResult& result);

}  // namespace recap::estimation
