// Running a study: one capture per sample on all cores, appended to runs.csv as each one
// finishes, so that an interrupted study resumes where it stopped.
//
//   Study study = Study::FromFile("scenarios/paper-robustness.study.toml");
//   StudyFolder folder(study, "results/robustness", /*force=*/false);  // creates or resumes
//   RunOptions options;
//   options.threads = 2;                             // 0: every core
//   RunStudy(study, folder, options);                // runs folder.Pending()
//   WriteSummaries(study, folder);                   // summary.json, summary.md (summary.h)
//
// A result folder holds
//   fingerprint.txt  the study's settings (Study::Fingerprint), written first
//   study.toml       the study file as it was read
//   scenario.toml    the resolved base scenario (defaults and [study] set applied)
//   runs.csv         a header and one row per finished sample, in the order they finished
//   summary.json, summary.md   written at the end (and again on every resume)
//
// Crash safety: every row is formatted first and written with one write(2) on a file
// opened O_APPEND, so a kill leaves whole rows plus at most one torn last line (no newline
// yet). Opening the folder again cuts such a line off and skips the finished samples; the
// interrupted sample runs again, so every sample ends up exactly once. fsync runs every
// few seconds and at the end, which guards the rows against a power cut too.
//
// Every sample's result depends on (study, sample index) only, so runs.csv sorted by sample
// is the same for any number of threads or MPI ranks; only wall_time_s differs.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "recap/studies/study.h"

namespace recap::studies {

// The outcome names of runs.csv: planner::ToString(Outcome) plus INVALID, a sample whose
// drawn values the scenario rejects (a key out of range, inconsistent geometry).
inline constexpr const char* kInvalidOutcome = "INVALID";

// One row of runs.csv.
struct RunRow {
  int64_t sample = 0;
  uint64_t seed = 0;            // SampleSeed(study seed, sample)
  std::vector<double> values;   // one per Study::keys(), file units
  std::string outcome;          // CAPTURED, ESCAPED, TIMEOUT, FAULT or INVALID
  std::vector<double> metrics;  // one per MetricColumns(); NaN when not defined
  std::string message;          // why, for FAULT and INVALID; runs.csv writes ',' as ';',
                                // '"' as ', line breaks as spaces
  double wall_time = 0.0;       // [s], the one column that differs between runs
};

// The metric columns after `outcome`, with units in the names as in summary.json of
// `recap simulate`: capture_time_s, end_time_s, impacts_arm_1, ...
const std::vector<std::string>& MetricColumns();
// Index of `name` in MetricColumns().
size_t MetricIndex(const std::string& name);

std::string CsvHeader(const Study& study);   // with the newline
std::string FormatRow(const RunRow& row);    // with the newline; numbers round-trip exactly
// Parses a line of runs.csv (no newline) for a study with `keys` sampled keys; throws
// std::runtime_error naming the problem.
RunRow ParseRow(const std::string& line, size_t keys);

// Runs sample `sample` with planner::Simulate (record_samples = false). Never throws for a
// run that goes wrong: a rejected scenario is an INVALID row. With `cancel` set during the
// run the result is a FAULT "cancelled", which callers must not record.
RunRow RunSample(const Study& study, int64_t sample, const std::atomic<bool>* cancel = nullptr);

// A study's result folder (see above). Append is thread-safe.
class StudyFolder {
 public:
  // Creates the folder, or opens one started by the same study: throws std::invalid_argument
  // when the folder belongs to a different or changed study (the message lists what changed)
  // or is not a study folder, unless `force` (then it starts afresh).
  StudyFolder(const Study& study, std::filesystem::path path, bool force);
  ~StudyFolder();
  StudyFolder(const StudyFolder&) = delete;
  StudyFolder& operator=(const StudyFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // Rows found when the folder was opened (a resumed study) plus every row appended since.
  std::vector<RunRow> Rows() const;
  int64_t resumed() const { return resumed_; }
  // Samples without a row, in increasing order.
  std::vector<int64_t> Pending() const;
  void Append(const RunRow& row);
  void Sync();  // fsync runs.csv

 private:
  std::filesystem::path path_;
  int64_t samples_ = 0;
  size_t keys_ = 0;
  int fd_ = -1;
  int64_t resumed_ = 0;
  mutable std::mutex mutex_;
  std::vector<RunRow> rows_;
  std::vector<bool> done_;
  double last_sync_ = 0.0;  // steady clock [s]
};

struct RunOptions {
  int threads = 0;  // 0: every core (std::thread::hardware_concurrency)
  // Called after each finished sample with the number finished in this run and the number
  // this run set out to do; from worker threads, one call at a time.
  std::function<void(int64_t done, int64_t total)> progress;
  const std::atomic<bool>* cancel = nullptr;  // set to stop: samples in flight are dropped
};

struct RunStats {
  int64_t ran = 0;        // samples run and appended now
  double wall_time = 0.0; // [s]
  bool cancelled = false;
};

// Runs folder.Pending() in parallel (OpenMP, dynamic schedule: capture runs vary in length).
// An exception in a worker (an I/O error) stops the run and is rethrown.
RunStats RunStudy(const Study& study, StudyFolder& folder, const RunOptions& options);

}  // namespace recap::studies
