// MergeShards (runner.h): every rows file of a study's folders into one runs.csv sorted by
// sample, checked against the study, and the summaries.
#include <algorithm>
#include <fmt/format.h>
#include <optional>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/output.h"
#include "recap/studies/summary.h"
#include "runner_internal.h"

namespace recap::studies {
namespace fs = std::filesystem;
namespace {

// The columns that do not depend on the machine: the row without wall_time_s.
std::string DeterministicPart(RunRow row) {
  row.wall_time = 0.0;
  return FormatRow(row);
}

// Whether `row` is sample row.sample of `study`: its seed and drawn values (bit for bit).
bool IsSampleOf(const Study& study, const RunRow& row) {
  if (row.sample < 0 || row.sample >= study.samples()) return false;
  if (row.seed != SampleSeed(study.seed(), row.sample)) return false;
  return row.values == study.Draw(row.sample);
}

bool IsRowsFile(const std::string& name) {
  return name == "runs.csv" || (name.starts_with("runs.samples-") && name.ends_with(".csv"));
}

}  // namespace

MergeResult MergeShards(const Study& study, const fs::path& folder_in,
                        const std::vector<fs::path>& more) {
  fs::path folder = folder_in;
  if (folder.filename().empty()) folder = folder.parent_path();
  if (!fs::is_directory(folder)) {
    throw std::invalid_argument(fmt::format(
        "{}: no such study folder (run the shards into it first with --shard K/N)",
        folder.string()));
  }
  std::vector<fs::path> folders = {folder};
  folders.insert(folders.end(), more.begin(), more.end());
  std::vector<std::unique_ptr<common::FileLock>> locks;
  for (const fs::path& dir : folders) {
    if (!fs::is_directory(dir)) {
      throw std::invalid_argument(dir.string() + ": no such study folder");
    }
    if (!fs::exists(dir / "fingerprint.txt")) {
      throw std::invalid_argument(fmt::format(
          "{} is not a study result folder (no fingerprint.txt)", dir.string()));
    }
    internal::CheckStudyFolder(study, dir, "merge only folders of this study");
    locks.push_back(internal::LockWholeFolder(dir));
  }

  const std::string header = CsvHeader(study);
  const std::vector<std::string> header_fields = internal::HeaderFields(header);
  const size_t keys = study.keys().size();
  MergeResult result;
  std::vector<std::optional<RunRow>> by_sample(static_cast<size_t>(study.samples()));
  std::vector<std::string> where(static_cast<size_t>(study.samples()));
  for (const fs::path& dir : folders) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_regular_file() && IsRowsFile(entry.path().filename().string())) {
        files.push_back(entry.path());
      }
    }
    std::sort(files.begin(), files.end());  // runs.csv before runs.samples-*: a fixed order
    for (const fs::path& file : files) {
      const std::string text = internal::ReadFile(file);
      // A torn last record (a shard killed mid-write) is left out.
      const std::vector<common::CsvRecord> records =
          common::ReadCompleteCsvRecords(text, file.string()).records;
      if (records.empty()) continue;  // killed before its header was written
      if (records.front().fields != header_fields) {
        throw std::invalid_argument(fmt::format(
            "{}: its header is not this study's: '{}', expected '{}'", file.string(),
            text.substr(0, text.find('\n')), header.substr(0, header.size() - 1)));
      }
      result.files.push_back(file);
      for (size_t i = 1; i < records.size(); ++i) {
        const std::string at = fmt::format("{}:{}", file.string(), records[i].line);
        RunRow row;
        try {
          row = internal::ParseRowFields(records[i].fields, keys);
        } catch (const std::exception& e) {
          throw std::runtime_error(fmt::format("{}: {}", at, e.what()));
        }
        if (!IsSampleOf(study, row)) {
          throw std::invalid_argument(fmt::format(
              "{}: sample {} is not sample {} of {} (its seed or drawn values differ): a shard "
              "of another study?",
              at, row.sample, row.sample, study.source_name()));
        }
        std::optional<RunRow>& slot = by_sample[static_cast<size_t>(row.sample)];
        if (slot) {
          if (DeterministicPart(*slot) != DeterministicPart(row)) {
            throw std::invalid_argument(fmt::format(
                "sample {} differs between {} and {}: not the same study or recap version",
                row.sample, where[static_cast<size_t>(row.sample)], at));
          }
          ++result.duplicates;
          continue;
        }
        where[static_cast<size_t>(row.sample)] = at;
        slot = std::move(row);
      }
    }
  }

  std::string csv = header;
  std::vector<RunRow> rows;
  for (int64_t k = 0; k < study.samples(); ++k) {
    const std::optional<RunRow>& slot = by_sample[static_cast<size_t>(k)];
    if (!slot) {
      if (!result.missing.empty() && result.missing.back().end == k) {
        ++result.missing.back().end;
      } else {
        result.missing.push_back({k, k + 1});
      }
      continue;
    }
    csv += FormatRow(*slot);
    rows.push_back(*slot);
  }
  result.rows = static_cast<int64_t>(rows.size());
  common::WriteFileAtomically(folder / "runs.csv", csv);
  const nlohmann::json summary = StudySummary(study, rows);
  common::WriteFileAtomically(folder / "summary.json", summary.dump(2) + "\n");
  common::WriteFileAtomically(folder / "summary.md", SummaryMarkdown(summary));
  return result;
}

}  // namespace recap::studies
