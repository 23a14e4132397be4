// summary.json and summary.md of a study: what `recap montecarlo` reports at the end.
//
//   nlohmann::json s = StudySummary(study, folder.Rows());
//   s["success"]["rate"], s["success"]["wilson_95"]      // [low, high]
//   s["capture_time_s"]["p90"]                            // over CAPTURED runs
//   s["outcomes"]["TIMEOUT"], s["correlations"][0]["with_capture_time"]
//   std::string md = SummaryMarkdown(s);
//
// Rates count every finished sample, INVALID ones included (they are failures of the
// study's distributions, listed apart in "outcomes"). The correlations are Spearman's rho
// of each sampled key with t_c over the captured runs, and with success (1 CAPTURED, 0
// otherwise) over all runs; null when undefined (a key without spread, fewer than 2 runs).
// Wall time appears in neither file, so a summary is the same for any thread count.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recap/studies/runner.h"
#include "recap/studies/study.h"

namespace recap::studies {

nlohmann::json StudySummary(const Study& study, std::vector<RunRow> rows);
std::string SummaryMarkdown(const nlohmann::json& summary);
// Both files, each written atomically into the folder.
void WriteSummaries(const Study& study, const StudyFolder& folder);

}  // namespace recap::studies
