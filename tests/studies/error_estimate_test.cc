// A study's integration error, sample by sample (recap montecarlo --error-estimate): the
// default tolerances keep every sample's t_c within 1e-3 s of a run at a hundredth of them,
// a loose setting is caught on the samples, the estimate judges the very runs runs.csv
// holds, and its numbers do not depend on the thread count.
#include "recap/studies/error_estimate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "recap/common/csv.h"
#include "recap/planner/metrics.h"
#include "recap/studies/runner.h"
#include "recap/studies/statistics.h"

namespace recap::studies {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kScenarioFolder = std::string(RECAP_SOURCE_DIR) + "/scenarios";

// recap bench's study around paper-simulation, with `set` overrides of the base scenario.
Study BenchStudy(const std::string& set = "", int samples = 200) {
  const std::string text =
      "[study]\nscenario = \"paper-simulation.toml\"\nsamples = " + std::to_string(samples) +
      "\nseed = 7\n" + (set.empty() ? "" : "set = [" + set + "]\n") +
      "\n[distributions]\n"
      "\"target.mass\" = { dist = \"normal\", mean = 50.0, sd = 5.0 }\n"
      "\"target.spin_deg_s\" = { dist = \"uniform\", min = 8.0, max = 12.0 }\n"
      "\"contact.friction\" = { dist = \"uniform\", min = 0.08, max = 0.12 }\n";
  return Study::FromString(text, "bench.study.toml", kScenarioFolder);
}

std::vector<double> CaptureTimeErrors(const std::vector<SampleErrorEstimate>& estimates) {
  std::vector<double> errors;
  for (const auto& e : estimates) errors.push_back(e.error.capture_time);
  return errors;
}

TEST(StudyErrorEstimate, SamplesAreTheMiddlesOfEqualBlocks) {
  EXPECT_EQ(ErrorEstimateSamples(200, 4), (std::vector<int64_t>{25, 75, 125, 175}));
  EXPECT_EQ(ErrorEstimateSamples(5, 5), (std::vector<int64_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(ErrorEstimateSamples(7, 1), (std::vector<int64_t>{3}));
  for (const auto& [n, c] : {std::pair<int64_t, int64_t>{1000, 999}, {10, 3}, {3, 2}}) {
    const std::vector<int64_t> k = ErrorEstimateSamples(n, c);
    ASSERT_EQ(static_cast<int64_t>(k.size()), c);
    EXPECT_TRUE(std::is_sorted(k.begin(), k.end()));
    EXPECT_EQ(static_cast<int64_t>(std::set<int64_t>(k.begin(), k.end()).size()), c);
    EXPECT_GE(k.front(), 0);
    EXPECT_LT(k.back(), n);
  }
  try {
    ErrorEstimateSamples(5, 6);
    FAIL() << "6 of 5 samples accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("allowed 1 to 5"));
  }
  EXPECT_THROW(ErrorEstimateSamples(5, 0), std::invalid_argument);
}

// issue 16's accuracy condition over a study: the defaults' largest error over all 200
// samples is 1.1e-4 s (docs/performance.md, "The tolerance frontier").
TEST(StudyErrorEstimate, DefaultTolerancesKeepEverySampleWithinAMillisecond) {
  const Study study = BenchStudy();
  const std::vector<SampleErrorEstimate> estimates =
      EstimateStudyError(study, ErrorEstimateSamples(study.samples(), 4));
  ASSERT_EQ(estimates.size(), 4u);
  const size_t tc = MetricIndex(planner::metric::kCaptureTime);
  for (const SampleErrorEstimate& e : estimates) {
    EXPECT_EQ(e.outcome, "CAPTURED") << e.sample;
    EXPECT_TRUE(e.error.same_outcome) << e.sample;
    EXPECT_TRUE(e.error.same_impacts) << e.sample;
    EXPECT_LT(e.error.capture_time, 1e-3) << e.sample;
    EXPECT_LT(e.error.onsets, 1e-3) << e.sample;
    // The reference is a hundredth of the tolerances the run used.
    EXPECT_DOUBLE_EQ(e.error.reference_rtol, e.rtol / 100);
    EXPECT_DOUBLE_EQ(e.error.reference_atol, e.atol / 100);
    // It judges the run runs.csv holds for this sample, to the last bit.
    const RunRow row = RunSample(study, e.sample);
    EXPECT_EQ(row.metrics[tc], e.capture_time) << e.sample;
    EXPECT_EQ(std::abs(e.capture_time - e.error.reference_capture_time), e.error.capture_time);
  }
}

// At rtol 5e-7, atol 1e-8 paper-simulation itself is within 7.6e-5 s of converged, by
// chance: the error is not monotone in the tolerances. Over the study's 200 samples the same
// setting misses 1e-3 s on 131 (docs/performance.md). The estimate finds it on a few samples.
TEST(StudyErrorEstimate, ALooseToleranceIsCaughtOnTheSamples) {
  const Study tight = BenchStudy();
  const Study loose = BenchStudy("\"integrator.rtol=5e-7\", \"integrator.atol=1e-8\"");
  const std::vector<int64_t> samples = ErrorEstimateSamples(tight.samples(), 6);
  const std::vector<double> at_default = CaptureTimeErrors(EstimateStudyError(tight, samples));
  const std::vector<SampleErrorEstimate> estimates = EstimateStudyError(loose, samples);
  const std::vector<double> at_loose = CaptureTimeErrors(estimates);
  for (const SampleErrorEstimate& e : estimates) EXPECT_DOUBLE_EQ(e.rtol, 5e-7);
  EXPECT_LT(Percentile(at_default, 1.0), 1e-3);
  EXPECT_GT(Percentile(at_loose, 1.0), 1e-3);
  EXPECT_GT(Percentile(at_loose, 0.5), 10 * Percentile(at_default, 0.5));
}

TEST(StudyErrorEstimate, SameNumbersForAnyThreadCount) {
  const Study study = BenchStudy();
  const std::vector<int64_t> samples = ErrorEstimateSamples(study.samples(), 3);
  RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const auto a = EstimateStudyError(study, samples, one);
  const auto b = EstimateStudyError(study, samples, two);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].sample, b[i].sample);
    EXPECT_EQ(a[i].capture_time, b[i].capture_time);
    EXPECT_EQ(a[i].error.reference_capture_time, b[i].error.reference_capture_time);
    EXPECT_EQ(a[i].error.onsets, b[i].error.onsets);
  }
}

// A draw the scenario rejects (a negative mass) is an INVALID sample: reported, not run, and
// left out of the distributions, as in runs.csv.
TEST(StudyErrorEstimate, InvalidSamplesAreReportedAndLeftOutOfTheDistributions) {
  const Study study = Study::FromString(
      "[study]\nscenario = \"paper-simulation.toml\"\nsamples = 8\nseed = 3\n"
      "set = [\"run.t_max=2\"]\n\n[distributions]\n"
      "\"target.mass\" = { dist = \"normal\", mean = 1.0, sd = 50.0 }\n",
      "invalid.study.toml", kScenarioFolder);
  const auto estimates = EstimateStudyError(study, ErrorEstimateSamples(8, 8));
  ASSERT_EQ(estimates.size(), 8u);
  int invalid = 0;
  for (const auto& e : estimates) {
    if (e.outcome != kInvalidOutcome) continue;
    ++invalid;
    EXPECT_EQ(e.reference_outcome, kInvalidOutcome);
    EXPECT_THAT(e.message, HasSubstr("target.mass"));
    EXPECT_TRUE(std::isnan(e.error.capture_time));
  }
  const nlohmann::json s = ErrorEstimateSummary(study, estimates);
  EXPECT_GT(invalid, 0);
  EXPECT_LT(invalid, 8);
  EXPECT_EQ(s["invalid"].get<int>(), invalid);
  EXPECT_EQ(s["runs"].get<int>() + invalid, 8);
  // Nothing captures by t_max = 2 s: no t_c differences, but every run is judged.
  EXPECT_EQ(s["capture_time_error_s"]["runs"].get<int>(), 0);
  EXPECT_TRUE(s["capture_time_error_s"]["max"].is_null());
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The files: one CSV row per sample whose numbers read back exactly, and a summary that is
// the distribution of those rows.
TEST(StudyErrorEstimate, FilesHoldEverySampleAndTheirDistribution) {
  const Study study = BenchStudy();
  const auto estimates = EstimateStudyError(study, ErrorEstimateSamples(study.samples(), 3));
  const fs::path dir = fs::path(::testing::TempDir()) /
                       ("recap_error_estimate_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  WriteErrorEstimate(study, estimates, dir);
  const auto records = common::ReadCsv(ReadText(dir / "error_estimate.csv"), "csv");
  ASSERT_EQ(records.size(), 4u);
  const std::vector<std::string>& header = records[0].fields;
  const auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return static_cast<size_t>(it - header.begin());
  };
  double largest = 0.0;
  for (size_t i = 0; i < estimates.size(); ++i) {
    const auto& f = records[i + 1].fields;
    ASSERT_EQ(f.size(), header.size());
    EXPECT_EQ(std::stoll(f[column("sample")]), estimates[i].sample);
    EXPECT_EQ(std::stod(f[column("capture_time_error_s")]), estimates[i].error.capture_time);
    EXPECT_EQ(std::stod(f[column("reference_capture_time_s")]),
              estimates[i].error.reference_capture_time);
    EXPECT_EQ(f[column("same_impacts")], "1");
    largest = std::max(largest, estimates[i].error.capture_time);
  }
  const nlohmann::json s = nlohmann::json::parse(ReadText(dir / "error_estimate.json"));
  EXPECT_EQ(s["samples"].get<int>(), 3);
  EXPECT_EQ(s["same_outcome"].get<int>(), 3);
  EXPECT_EQ(s["capture_time_error_s"]["max"].get<double>(), largest);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace recap::studies
