#include "recap/studies/summary.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "recap/common/output.h"
#include "recap/planner/metrics.h"
#include "recap/studies/statistics.h"
#include "runner_internal.h"

namespace recap::studies {
namespace {

using internal::JsonNumber;

std::string Cell(const nlohmann::json& v, const char* format = "{:.3f}") {
  if (v.is_null()) return "-";
  return fmt::format(fmt::runtime(format), v.get<double>());
}

}  // namespace

nlohmann::json StudySummary(const Study& study, std::vector<RunRow> rows) {
  std::sort(rows.begin(), rows.end(),
            [](const RunRow& a, const RunRow& b) { return a.sample < b.sample; });
  const size_t tc = MetricIndex(planner::metric::kCaptureTime);
  std::vector<double> capture_times;
  std::map<std::string, int64_t> outcomes = {
      {"CAPTURED", 0}, {"ESCAPED", 0}, {"TIMEOUT", 0}, {"FAULT", 0}, {kInvalidOutcome, 0}};
  for (const RunRow& row : rows) {
    ++outcomes[row.outcome];
    if (row.outcome == "CAPTURED") capture_times.push_back(row.metrics[tc]);
  }
  const int64_t n = static_cast<int64_t>(rows.size());
  const int64_t captured = outcomes["CAPTURED"];
  const Interval ci = WilsonInterval(captured, n);

  nlohmann::json s;
  s["study"] = study.source_name();
  s["scenario"] = study.scenario_path();
  s["scenario_hash"] = study.base().Hash();
  s["seed"] = study.seed();
  s["samples"] = study.samples();
  s["finished"] = n;
  s["success"] = {{"captured", captured},
                  {"runs", n},
                  {"rate", n > 0 ? JsonNumber(static_cast<double>(captured) / n) : nullptr},
                  {"wilson_95", {ci.low, ci.high}}};
  s[planner::metric::kCaptureTime] = {{"runs", capture_times.size()},
                         {"mean", JsonNumber(Mean(capture_times))},
                         {"min", JsonNumber(Percentile(capture_times, 0.0))},
                         {"median", JsonNumber(Percentile(capture_times, 0.5))},
                         {"p90", JsonNumber(Percentile(capture_times, 0.9))},
                         {"p99", JsonNumber(Percentile(capture_times, 0.99))},
                         {"max", JsonNumber(Percentile(capture_times, 1.0))}};
  s["outcomes"] = outcomes;
  nlohmann::json correlations = nlohmann::json::array();
  const std::vector<std::string> keys = study.keys();
  for (size_t k = 0; k < keys.size(); ++k) {
    std::vector<double> x_captured, x_all, success;
    for (const RunRow& row : rows) {
      x_all.push_back(row.values[k]);
      success.push_back(row.outcome == "CAPTURED" ? 1.0 : 0.0);
      if (row.outcome == "CAPTURED") x_captured.push_back(row.values[k]);
    }
    correlations.push_back({{"key", keys[k]},
                            {"distribution", study.distributions()[k].Describe()},
                            {"with_capture_time", JsonNumber(SpearmanCorrelation(x_captured,
                                                                             capture_times))},
                            {"with_success", JsonNumber(SpearmanCorrelation(x_all, success))}});
  }
  s["correlations"] = correlations;
  return s;
}

std::string SummaryMarkdown(const nlohmann::json& s) {
  std::string md = fmt::format("# Monte-Carlo study {}\n\n", s["study"].get<std::string>());
  md += fmt::format("Base scenario `{}` (hash {}), seed {}, {} of {} samples finished.\n\n",
                    s["scenario"].get<std::string>(), s["scenario_hash"].get<std::string>(),
                    s["seed"].get<uint64_t>(), s["finished"].get<int64_t>(),
                    s["samples"].get<int64_t>());
  const nlohmann::json& success = s["success"];
  md += fmt::format(
      "## Success\n\nCAPTURED in {} of {} runs: {} (Wilson 95% interval {} to {}).\n\n",
      success["captured"].get<int64_t>(), success["runs"].get<int64_t>(),
      success["rate"].is_null() ? "-" : fmt::format("{:.1f}%", 100 * success["rate"].get<double>()),
      fmt::format("{:.1f}%", 100 * success["wilson_95"][0].get<double>()),
      fmt::format("{:.1f}%", 100 * success["wilson_95"][1].get<double>()));
  md += "| Outcome | Runs |\n| --- | ---: |\n";
  for (const char* outcome : {"CAPTURED", "ESCAPED", "TIMEOUT", "FAULT", kInvalidOutcome}) {
    md += fmt::format("| {} | {} |\n", outcome, s["outcomes"][outcome].get<int64_t>());
  }
  const nlohmann::json& t = s[planner::metric::kCaptureTime];
  md += fmt::format("\n## Capture time t_c over {} captured runs [s]\n\n", t["runs"].get<size_t>());
  md += "| mean | min | median | p90 | p99 | max |\n| ---: | ---: | ---: | ---: | ---: | ---: |\n";
  md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", Cell(t["mean"]), Cell(t["min"]),
                    Cell(t["median"]), Cell(t["p90"]), Cell(t["p99"]), Cell(t["max"]));
  md += "\n## Rank correlation (Spearman) of each sampled key\n\n";
  md += "| Key | Distribution | with t_c | with success |\n| --- | --- | ---: | ---: |\n";
  for (const nlohmann::json& c : s["correlations"]) {
    md += fmt::format("| `{}` | {} | {} | {} |\n", c["key"].get<std::string>(),
                      c["distribution"].get<std::string>(), Cell(c["with_capture_time"], "{:+.3f}"),
                      Cell(c["with_success"], "{:+.3f}"));
  }
  return md;
}

void WriteSummaries(const Study& study, const StudyFolder& folder) {
  const nlohmann::json s = StudySummary(study, folder.Rows());
  common::WriteFileAtomically(folder.path() / "summary.json", s.dump(2) + "\n");
  common::WriteFileAtomically(folder.path() / "summary.md", SummaryMarkdown(s));
}

}  // namespace recap::studies
