// What the parts of the runner (runner.h) share:
//   runner.cc         running: RunSample, shard ranges, ParallelFor, RunStudy
//   runs_csv.cc       the rows of runs.csv: CsvHeader, FormatRow, ParseRow
//   study_folder.cc   a result folder: its checks and locks, resume and append (StudyFolder)
//   merge_shards.cc   MergeShards: the shards' rows into runs.csv and the summaries
//   error_estimate.cc a study's integration error, on runs equal to runs.csv's
#pragma once

#include <atomic>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "recap/common/output.h"
#include "recap/planner/simulator.h"
#include "recap/studies/runner.h"

namespace recap::studies::internal {

inline double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// A number for summary.json and error_estimate.json: null when not finite (JSON has no NaN).
inline nlohmann::json JsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// The scenario of a sample with these drawn values, or nullopt with *why set when the
// scenario rejects them (common::ParseError: a value outside its key's range, geometry that
// does not fit): an INVALID sample, a result of the study rather than an error.
std::optional<planner::Scenario> SampleScenario(const Study& study,
                                                const std::vector<double>& values,
                                                std::string* why);

// The options of a study's runs (RunSample), so that every run of a sample elsewhere (the
// error estimate) is the one runs.csv holds: metrics only, no time series.
inline planner::SimulationOptions SampleSimulationOptions(const std::atomic<bool>* cancel) {
  planner::SimulationOptions options;
  options.record_samples = false;
  options.cancel = cancel;
  return options;
}

// Throws std::runtime_error "<what> <path>: <strerror(errno)>".
[[noreturn]] void FailErrno(const std::string& what, const std::filesystem::path& path);
// The whole file; throws std::runtime_error when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

// The header row's fields as written (CsvHeader), for comparing with a file's.
std::vector<std::string> HeaderFields(const std::string& header);
// A record of runs.csv, read by common::ReadCsv, as a row; throws std::runtime_error.
RunRow ParseRowFields(const std::vector<std::string>& fields, size_t keys);

// Throws std::invalid_argument unless `dir` is an empty folder or one of `study` (its
// fingerprint.txt); `remedy` ends the message.
void CheckStudyFolder(const Study& study, const std::filesystem::path& dir,
                      const std::string& remedy);
// The folder's own lock, exclusive; a refusal lists the shards that hold it shared.
std::unique_ptr<common::FileLock> LockWholeFolder(const std::filesystem::path& dir);

}  // namespace recap::studies::internal
