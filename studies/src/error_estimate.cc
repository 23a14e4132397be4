// A study's integration error, sample by sample (error_estimate.h).
#include "recap/studies/error_estimate.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/format.h"
#include "recap/common/output.h"
#include "recap/studies/statistics.h"
#include "runner_internal.h"

namespace recap::studies {
namespace {

using internal::JsonNumber;

// A CSV cell: the shortest exact form, empty when not finite.
std::string CsvNumber(double v) {
  return std::isfinite(v) ? common::FormatNumber(v) : std::string();
}

SampleErrorEstimate EstimateSample(const Study& study, int64_t sample,
                                   const std::atomic<bool>* cancel) {
  SampleErrorEstimate e;
  e.sample = sample;
  const std::optional<planner::Scenario> scenario =
      internal::SampleScenario(study, study.Draw(sample), &e.message);
  if (!scenario) {  // INVALID, as in runs.csv: nothing to run
    e.outcome = e.reference_outcome = kInvalidOutcome;
    return e;
  }
  // RunSample's scenario and options, so that this is the run runs.csv holds.
  const planner::SimulationOptions options = internal::SampleSimulationOptions(cancel);
  const planner::RunResult run = planner::Simulate(*scenario, options);
  e.outcome = planner::ToString(run.outcome);
  if (run.outcome == planner::Outcome::kCaptured) e.capture_time = run.capture_time;
  e.rtol = run.rtol;
  e.atol = run.atol;
  e.error = planner::EstimateIntegrationError(*scenario, run, options);
  e.reference_outcome = planner::ToString(e.error.reference_outcome);
  return e;
}

}  // namespace

std::vector<int64_t> ErrorEstimateSamples(int64_t samples, int64_t count) {
  if (count < 1 || count > samples) {
    throw std::invalid_argument(fmt::format(
        "{} samples for the error estimate: allowed 1 to {} (the study's samples)", count,
        samples));
  }
  std::vector<int64_t> chosen;
  chosen.reserve(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) {
    // 128-bit products: exact for any int64 sizes; the middles of equal blocks are distinct.
    chosen.push_back(static_cast<int64_t>(static_cast<__int128>(2 * i + 1) * samples /
                                          (2 * static_cast<__int128>(count))));
  }
  return chosen;
}

std::vector<SampleErrorEstimate> EstimateStudyError(const Study& study,
                                                    const std::vector<int64_t>& samples,
                                                    const RunOptions& options) {
  std::vector<std::optional<SampleErrorEstimate>> slots(samples.size());
  std::atomic<int64_t> done{0};
  std::mutex progress_mutex;
  const int64_t total = static_cast<int64_t>(samples.size());
  const std::atomic<bool>* cancel = options.cancel;
  ParallelFor(total, options.threads, [&](int64_t i) {
    if (cancel && cancel->load()) return;
    SampleErrorEstimate e = EstimateSample(study, samples[static_cast<size_t>(i)], cancel);
    if (cancel && cancel->load()) return;  // possibly cut short: not an estimate
    slots[static_cast<size_t>(i)] = std::move(e);
    const int64_t finished = ++done;
    if (options.progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(finished, total);
    }
  });
  std::vector<SampleErrorEstimate> result;
  for (auto& slot : slots) {
    if (slot) result.push_back(std::move(*slot));
  }
  std::sort(result.begin(), result.end(),
            [](const auto& a, const auto& b) { return a.sample < b.sample; });
  return result;
}

nlohmann::json ErrorEstimateSummary(const Study& study,
                                    const std::vector<SampleErrorEstimate>& estimates) {
  std::vector<double> capture, onsets;
  int64_t run = 0, same_outcome = 0, same_impacts = 0, invalid = 0;
  for (const SampleErrorEstimate& e : estimates) {
    if (e.outcome == kInvalidOutcome) {
      ++invalid;
      continue;
    }
    ++run;
    same_outcome += e.error.same_outcome ? 1 : 0;
    same_impacts += e.error.same_impacts ? 1 : 0;
    if (std::isfinite(e.error.capture_time)) capture.push_back(e.error.capture_time);
    if (std::isfinite(e.error.onsets)) onsets.push_back(e.error.onsets);
  }
  const auto distribution = [](const std::vector<double>& v) {
    return nlohmann::json{{"runs", v.size()},
                          {"median", JsonNumber(Percentile(v, 0.5))},
                          {"p90", JsonNumber(Percentile(v, 0.9))},
                          {"max", JsonNumber(Percentile(v, 1.0))}};
  };
  nlohmann::json s;
  s["study"] = study.source_name();
  s["samples"] = estimates.size();
  s["runs"] = run;
  s["invalid"] = invalid;
  s["reference"] =
      "each sample again at a hundredth of the tolerances it used (rtol not below 1e-12, "
      "contact scaling off)";
  s["same_outcome"] = same_outcome;
  s["same_impacts"] = same_impacts;
  // Over the samples both runs captured.
  s["capture_time_error_s"] = distribution(capture);
  // Over the samples with the same impact sequence: the largest difference of an onset.
  s["onset_error_s"] = distribution(onsets);
  return s;
}

std::string ErrorEstimateCsv(const std::vector<SampleErrorEstimate>& estimates) {
  std::string csv = common::CsvLine(
      {"sample", "outcome", "reference_outcome", "capture_time_s", "reference_capture_time_s",
       "capture_time_error_s", "onset_error_s", "same_outcome", "same_impacts", "rtol", "atol",
       "reference_rtol", "reference_atol", "message"});
  for (const SampleErrorEstimate& e : estimates) {
    const bool ran = e.outcome != kInvalidOutcome;
    csv += common::CsvLine({std::to_string(e.sample), e.outcome, e.reference_outcome,
                            CsvNumber(e.capture_time), CsvNumber(e.error.reference_capture_time),
                            CsvNumber(e.error.capture_time), CsvNumber(e.error.onsets),
                            ran ? (e.error.same_outcome ? "1" : "0") : "",
                            ran ? (e.error.same_impacts ? "1" : "0") : "", CsvNumber(e.rtol),
                            CsvNumber(e.atol), ran ? CsvNumber(e.error.reference_rtol) : "",
                            ran ? CsvNumber(e.error.reference_atol) : "", e.message});
  }
  return csv;
}

void WriteErrorEstimate(const Study& study, const std::vector<SampleErrorEstimate>& estimates,
                        const std::filesystem::path& folder) {
  common::WriteFileAtomically(folder / "error_estimate.csv", ErrorEstimateCsv(estimates));
  common::WriteFileAtomically(folder / "error_estimate.json",
                              ErrorEstimateSummary(study, estimates).dump(2) + "\n");
}

}  // namespace recap::studies
