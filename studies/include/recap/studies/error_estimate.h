// The integration error of a study, judged sample by sample as `recap simulate
// --error-estimate` judges one run (planner::EstimateIntegrationError): each chosen sample
// runs at the study's tolerances and again at a hundredth of them (rtol not below 1e-12,
// contact scaling off), and the differences of t_c and of the impact onsets estimate its
// error. `recap montecarlo --error-estimate N` (docs/montecarlo.md).
//
//   std::vector<int64_t> k = ErrorEstimateSamples(study.samples(), 20);
//   std::vector<SampleErrorEstimate> e = EstimateStudyError(study, k, options);
//   WriteErrorEstimate(e, folder.path());   // error_estimate.csv, error_estimate.json
//
// Why a study needs its own: t_c's error is not monotone in the tolerances, so the nominal
// scene can be close by chance where most samples are not. At rtol 5e-7, atol 1e-8
// paper-simulation is 7.6e-5 s from its converged t_c, while 131 of the 200 samples of a
// study around it miss by more than 1e-3 s (docs/performance.md, "The tolerance frontier").
//
// The run at the study's tolerances is the one runs.csv holds (the same scenario and
// options, so the same numbers); the estimate does not read runs.csv, so it needs no
// finished study. Each sample's result depends on the study and the sample only, not on the
// thread count.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recap/planner/simulator.h"
#include "recap/studies/runner.h"
#include "recap/studies/study.h"

namespace recap::studies {

struct SampleErrorEstimate {
  int64_t sample = 0;
  std::string outcome;            // of the run at the study's tolerances (runner.h's names)
  std::string reference_outcome;  // of the reference run; INVALID samples have neither run
  double capture_time = NAN;      // t_c at the study's tolerances [s]
  double rtol = NAN, atol = NAN;  // the tolerances that run used (after contact scaling)
  planner::ErrorEstimate error;   // the reference's tolerances and the differences
  std::string message;            // why, for INVALID
};

// `count` samples spread evenly over [0, samples): the middles of `count` equal blocks,
// floor((2 i + 1) samples / (2 count)). Throws std::invalid_argument unless
// 1 <= count <= samples.
std::vector<int64_t> ErrorEstimateSamples(int64_t samples, int64_t count);

// Runs each sample twice (at the study's tolerances and the reference), in parallel on
// options.threads; options.progress is called after each sample. With options.cancel set
// the samples not yet finished are left out of the result (check the cancel flag).
std::vector<SampleErrorEstimate> EstimateStudyError(const Study& study,
                                                    const std::vector<int64_t>& samples,
                                                    const RunOptions& options = {});

// error_estimate.json: the samples, how many kept their outcome and impact sequence, and the
// distribution (median, p90, max) of |t_c - t_c,ref| over the samples both runs captured and
// of the onsets' largest difference.
nlohmann::json ErrorEstimateSummary(const Study& study,
                                    const std::vector<SampleErrorEstimate>& estimates);
// The text of error_estimate.csv: a header and one row per sample, in the order given
// (EstimateStudyError's: by sample), numbers in their shortest exact form.
std::string ErrorEstimateCsv(const std::vector<SampleErrorEstimate>& estimates);
// error_estimate.csv and error_estimate.json (ErrorEstimateSummary), each written atomically
// into `folder`.
void WriteErrorEstimate(const Study& study, const std::vector<SampleErrorEstimate>& estimates,
                        const std::filesystem::path& folder);

}  // namespace recap::studies
