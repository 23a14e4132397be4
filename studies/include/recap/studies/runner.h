// Running a study: one capture per sample on all cores, appended to runs.csv as each one
// finishes, so that an interrupted study resumes where it stopped.
//
//   Study study = Study::FromFile("scenarios/paper-robustness.study.toml");
//   StudyFolder folder(study, "results/robustness", /*force=*/false);  // creates or resumes
//   RunOptions options;
//   options.threads = 2;                             // 0: AvailableCpus()
//   RunStudy(study, folder, options);                // runs folder.Pending()
//   WriteSummaries(study, folder);                   // summary.json, summary.md (summary.h)
//
// A result folder holds
//   fingerprint.txt  the study's settings (Study::Fingerprint), written first
//   study.toml       the study file as it was read
//   scenario.toml    the resolved base scenario (defaults and [study] set applied)
//   runs.csv         a header and one row per finished sample, in the order they finished
//                    (after MergeShards: sorted by sample)
//   runs.samples-A-B.csv   a shard's rows (see Shards below)
//   summary.json, summary.md   written at the end (and again on every resume)
//
// Crash safety: every row is formatted first and written with one write(2) on a file
// opened O_APPEND, so a kill leaves whole rows plus at most one torn last line (no newline
// yet). Opening the folder again cuts such a line off and skips the finished samples; the
// interrupted sample runs again, so every sample ends up exactly once. fsync runs every
// few seconds and at the end, which guards the rows against a power cut too.
//
// Every sample's result depends on (study, sample index) only, so runs.csv sorted by sample
// is the same for any number of threads, MPI ranks or shards; only wall_time_s differs.
//
// Shards (a Slurm job array, several machines): a StudyFolder opened with a SampleRange
// runs only those samples and appends them to its own rows file, runs.samples-A-B.csv
// (samples A to B - 1, same columns as runs.csv), resuming from that file alone. Any number
// of shards share one folder; MergeShards then writes runs.csv (sorted by sample) and the
// summaries of them all, equal to a single run's.
//
// Locks (common::FileLock): a whole-study run and MergeShards hold the folder's lock
// `.NAME.lock` (beside the folder) exclusively; a shard holds it shared and its rows file's
// lock `NAME/.runs.samples-A-B.csv.lock` exclusively. So shards run side by side, but never
// two copies of one shard, nor a shard beside a whole-study run, a merge or --force. A
// refused open throws common::FolderInUse naming the holder.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "recap/common/output.h"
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
  std::vector<double> metrics;  // one per MetricColumns(); NaN when not defined (empty cell)
  std::string message;          // why, for FAULT and INVALID; runs.csv quotes it (RFC 4180)
                                // when it holds a comma, '"' or a line break
  double wall_time = 0.0;       // [s], the one column that differs between runs
};

// The metric columns after `outcome`: the names of planner::RunMetrics() (metrics.h), as in
// summary.json of `recap simulate`: capture_time_s, end_time_s, impacts_arm_1, ... A metric
// that is not defined is an empty cell.
const std::vector<std::string>& MetricColumns();
// Index of `name` in MetricColumns().
size_t MetricIndex(const std::string& name);

std::string CsvHeader(const Study& study);   // with the newline
std::string FormatRow(const RunRow& row);    // with the newline; numbers round-trip exactly
// Parses a record of runs.csv (FormatRow's text, with or without its newline; a quoted
// message may hold commas and line breaks) for a study with `keys` sampled keys; throws
// std::runtime_error naming the problem.
RunRow ParseRow(const std::string& line, size_t keys);

// Runs sample `sample` with planner::Simulate (record_samples = false). Never throws for a
// run that goes wrong: a rejected scenario is an INVALID row. With `cancel` set during the
// run the result is a FAULT "cancelled", which callers must not record.
RunRow RunSample(const Study& study, int64_t sample, const std::atomic<bool>* cancel = nullptr);

// Samples begin to end - 1 of a study.
struct SampleRange {
  int64_t begin = 0, end = 0;
  int64_t size() const { return end - begin; }
  bool operator==(const SampleRange&) const = default;
};

// Shard k of n (1 <= k <= n) of `samples`: the contiguous block
// [floor((k - 1) samples / n), floor(k samples / n)). The n shards cover every sample once;
// their sizes differ by at most one. Throws std::invalid_argument for k or n out of range.
SampleRange ShardRange(int64_t samples, int64_t k, int64_t n);
// "runs.samples-A-B.csv": the rows file of the shard running samples A to B - 1.
std::string ShardRowsFile(const SampleRange& range);

// A study's result folder (see above). Append is thread-safe.
class StudyFolder {
 public:
  // Creates the folder, or opens one started by the same study: throws std::invalid_argument
  // when the folder belongs to a different or changed study (the message lists what changed)
  // or is not a study folder, unless `force` (then it starts afresh), and
  // common::FolderInUse when another process holds it (see Locks above).
  // With `shard`, only its samples and its own rows file; `force` then discards that file
  // alone, and a folder of another study is refused even with `force` (other shards may be
  // using it).
  StudyFolder(const Study& study, std::filesystem::path path, bool force,
              std::optional<SampleRange> shard = std::nullopt);
  ~StudyFolder();
  StudyFolder(const StudyFolder&) = delete;
  StudyFolder& operator=(const StudyFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // runs.csv, or the shard's rows file.
  const std::filesystem::path& rows_path() const { return rows_path_; }
  const std::optional<SampleRange>& shard() const { return shard_; }
  // The samples this folder (or shard) is to hold: study.samples(), or the shard's size.
  int64_t target() const { return range_.size(); }
  // Rows found when the folder was opened (a resumed study) plus every row appended since.
  std::vector<RunRow> Rows() const;
  int64_t resumed() const { return resumed_; }
  // Samples without a row, in increasing order.
  std::vector<int64_t> Pending() const;
  void Append(const RunRow& row);
  void Sync();  // fsync runs.csv

 private:
  std::filesystem::path path_, rows_path_;
  std::optional<SampleRange> shard_;
  SampleRange range_;
  std::unique_ptr<common::FileLock> folder_lock_, shard_lock_;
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
  int threads = 0;  // 0: every CPU this process may run on (AvailableCpus())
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

// The CPUs this process may run on: sched_getaffinity (taskset, cgroup cpusets, Slurm's
// binding), at least 1.
int AvailableCpus();

// Runs fn(i) for i in [0, count) on `threads` threads (0: AvailableCpus()): the parallel
// engine of RunStudy and of robust tuning (tuning/). OpenMP, dynamic schedule, one index per
// chunk (capture runs differ in length by an order of magnitude). Each call must write only
// its own slot, so that results do not depend on the thread count. After an exception the
// indices not yet started are skipped, and the first one is rethrown once every thread has
// stopped. One thread (or count <= 1) runs in the calling thread, so a caller inside another
// ParallelFor may pass 1.
void ParallelFor(int64_t count, int threads, const std::function<void(int64_t)>& fn);

// Runs folder.Pending() in parallel (ParallelFor). An exception in a worker (an I/O error)
// stops the run and is rethrown.
RunStats RunStudy(const Study& study, StudyFolder& folder, const RunOptions& options);

}  // namespace recap::studies

namespace recap::studies {

// What MergeShards found.
struct MergeResult {
  std::vector<std::filesystem::path> files;  // the rows files read, in order
  int64_t rows = 0;                          // distinct samples now in runs.csv
  int64_t duplicates = 0;                    // rows found again in another file (identical)
  std::vector<SampleRange> missing;          // samples no file holds yet
};

// Combines runs.csv and every runs.samples-*.csv of `folder`, and of each folder in `more`
// (shards run elsewhere and copied back), into `folder`/runs.csv sorted by sample, and writes
// summary.json and summary.md: the same files, wall_time_s aside, as one run of the whole
// study. Holds the lock of every folder exclusively, so it refuses (common::FolderInUse)
// while a shard still runs. Throws std::invalid_argument for a folder of a different study
// (its fingerprint.txt), a row whose seed or drawn values are not this study's sample (a
// shard copied in from another study), or a sample found twice with different results.
// A torn last line (a killed shard) is skipped. Missing samples are reported, not an error.
MergeResult MergeShards(const Study& study, const std::filesystem::path& folder,
                        const std::vector<std::filesystem::path>& more = {});

}  // namespace recap::studies
