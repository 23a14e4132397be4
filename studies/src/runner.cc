#include "recap/studies/runner.h"

#include <fcntl.h>
#include <sched.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <fmt/format.h>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "recap/common/csv.h"
#include "recap/common/format.h"
#include "recap/common/output.h"
#include "recap/planner/metrics.h"
#include "recap/planner/simulator.h"
#include "recap/studies/summary.h"

namespace recap::studies {
namespace fs = std::filesystem;
namespace {

constexpr double kSyncInterval = 2.0;  // [s] between fsyncs of runs.csv

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

[[noreturn]] void FailErrno(const std::string& what, const fs::path& path) {
  throw std::runtime_error(fmt::format("{} {}: {}", what, path.string(), std::strerror(errno)));
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) FailErrno("cannot read", path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The header row's fields as written (CsvHeader), for comparing with a file's.
std::vector<std::string> HeaderFields(const std::string& header) {
  return common::ReadCsv(header, "the header").front().fields;
}

double ParseDouble(const std::string& field) {
  if (field.empty()) return NAN;  // a missing value
  double value = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), value);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) {
    throw std::runtime_error("'" + field + "' is not a number");
  }
  return value;
}

template <typename Int>
Int ParseInteger(const std::string& field) {
  Int value = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), value);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) {
    throw std::runtime_error("'" + field + "' is not an integer");
  }
  return value;
}

}  // namespace

const std::vector<std::string>& MetricColumns() {
  static const std::vector<std::string> columns = [] {
    std::vector<std::string> names;
    for (const planner::Metric& m : planner::RunMetrics()) names.push_back(m.name);
    return names;
  }();
  return columns;
}

size_t MetricIndex(const std::string& name) { return planner::MetricIndex(name); }

std::string CsvHeader(const Study& study) {
  std::string header = "sample,seed";
  for (const std::string& key : study.keys()) header += fmt::format(",{}", key);
  header += fmt::format(",{}", planner::metric::kOutcome);
  for (const std::string& column : MetricColumns()) header += fmt::format(",{}", column);
  header += fmt::format(",message,{}\n", planner::metric::kWallTime);
  return header;
}

std::string FormatRow(const RunRow& row) {
  std::string line = fmt::format("{},{}", row.sample, row.seed);
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "," + string here.
  auto field = [&line](const std::string& text) {
    line += ',';
    line += text;
  };
  for (double v : row.values) field(common::FormatNumber(v));
  field(row.outcome);
  // A metric that is not defined (t_c without capture) is an empty cell (metrics.h).
  for (double v : row.metrics) field(std::isfinite(v) ? common::FormatNumber(v) : std::string());
  field(common::CsvField(row.message));
  field(fmt::format("{:.6f}", row.wall_time));
  line += '\n';
  return line;
}

namespace {

// A record of runs.csv, read by common::ReadCsv, as a row; throws std::runtime_error.
RunRow ParseRowFields(const std::vector<std::string>& fields, size_t keys) {
  const size_t expected = 2 + keys + 1 + MetricColumns().size() + 2;
  if (fields.size() != expected) {
    throw std::runtime_error(
        fmt::format("has {} fields, the header {}", fields.size(), expected));
  }
  RunRow row;
  size_t i = 0;
  row.sample = ParseInteger<int64_t>(fields[i++]);
  row.seed = ParseInteger<uint64_t>(fields[i++]);
  for (size_t k = 0; k < keys; ++k) row.values.push_back(ParseDouble(fields[i++]));
  row.outcome = fields[i++];
  for (size_t m = 0; m < MetricColumns().size(); ++m) row.metrics.push_back(ParseDouble(fields[i++]));
  row.message = fields[i++];
  row.wall_time = ParseDouble(fields[i++]);
  return row;
}

}  // namespace

RunRow ParseRow(const std::string& line, size_t keys) {
  std::vector<common::CsvRecord> records;
  try {
    records = common::ReadCsv(line, "");
  } catch (const common::ParseError& e) {
    throw std::runtime_error(
        fmt::format("column {}: {}", e.diagnostic().column, e.diagnostic().message));
  }
  if (records.size() != 1) {
    throw std::runtime_error(fmt::format("holds {} records, not one", records.size()));
  }
  return ParseRowFields(records.front().fields, keys);
}

RunRow RunSample(const Study& study, int64_t sample, const std::atomic<bool>* cancel) {
  RunRow row;
  row.sample = sample;
  row.seed = SampleSeed(study.seed(), sample);
  row.values = study.Draw(sample);
  const double start = SteadySeconds();
  planner::Scenario scenario;
  try {
    scenario = study.Resolve(row.values).Build();
  } catch (const std::exception& e) {
    // planner::InputError: a drawn value outside its key's range or geometry that does not
    // fit. A result of the study (its distributions reach such values), not an error.
    row.outcome = kInvalidOutcome;
    row.message = e.what();
    row.metrics.assign(MetricColumns().size(), NAN);
    row.wall_time = SteadySeconds() - start;
    return row;
  }
  planner::SimulationOptions options;
  options.record_samples = false;
  options.cancel = cancel;
  const planner::RunResult result = planner::Simulate(scenario, options);
  row.outcome = planner::ToString(result.outcome);
  row.metrics = planner::MetricValues(result);
  if (result.outcome == planner::Outcome::kFault) row.message = result.message;
  row.wall_time = SteadySeconds() - start;
  return row;
}

SampleRange ShardRange(int64_t samples, int64_t k, int64_t n) {
  if (n < 1 || k < 1 || k > n) {
    throw std::invalid_argument(
        fmt::format("shard {}/{}: allowed K/N with 1 <= K <= N", k, n));
  }
  if (n > samples) {
    throw std::invalid_argument(fmt::format(
        "shard {}/{}: the study has only {} samples, so at most {} shards", k, n, samples,
        samples));
  }
  // 128-bit products: samples * k stays exact for any int64 sizes.
  const auto cut = [&](int64_t i) {
    return static_cast<int64_t>(static_cast<__int128>(samples) * i / n);
  };
  return {cut(k - 1), cut(k)};
}

std::string ShardRowsFile(const SampleRange& range) {
  return fmt::format("runs.samples-{}-{}.csv", range.begin, range.end);
}

namespace {

std::string FingerprintText(const Study& study) {
  std::string text;
  for (const std::string& line : study.Fingerprint()) text += line + "\n";
  return text;
}

// Throws std::invalid_argument unless `dir` is an empty folder or one of `study` (its
// fingerprint.txt); `remedy` ends the message.
void CheckStudyFolder(const Study& study, const fs::path& dir, const std::string& remedy) {
  const fs::path fingerprint = dir / "fingerprint.txt";
  if (!fs::is_directory(dir)) {
    throw std::invalid_argument(dir.string() + " exists and is not a folder");
  }
  if (!fs::exists(fingerprint)) {
    // Hidden files only (our locks, or the temporary files of a shard that is creating the
    // folder at this moment): an empty folder as far as results go.
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().filename().string().front() != '.') {
        throw std::invalid_argument(fmt::format(
            "{} is not a study result folder (no fingerprint.txt): {}", dir.string(), remedy));
      }
    }
    return;
  }
  const std::string found = ReadFile(fingerprint), expected = FingerprintText(study);
  if (found == expected) return;
  const std::vector<std::string> was = SplitLines(found), now = SplitLines(expected);
  std::string changes;
  for (const std::string& line : was) {
    if (std::find(now.begin(), now.end(), line) == now.end()) changes += "\n  folder: " + line;
  }
  for (const std::string& line : now) {
    if (std::find(was.begin(), was.end(), line) == was.end()) changes += "\n  now:    " + line;
  }
  throw std::invalid_argument(
      fmt::format("{} was started by a different study: {} changed since then:{}\n{}",
                  dir.string(), study.source_name(), changes, remedy));
}

// The shard locks of `dir` that some process holds now, for the message that refuses a
// whole-study run or a merge while shards run.
std::string RunningShards(const fs::path& dir) {
  std::string list;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(".runs.samples-") || !name.ends_with(".lock")) continue;
    const std::string holder = common::FileLock::HeldBy(entry.path());
    if (!holder.empty()) {
      list += fmt::format("\n  {}: {}", name.substr(1, name.size() - 6), holder);
    }
  }
  return list;
}

// The folder's own lock, exclusive; a refusal lists the shards that hold it shared.
std::unique_ptr<common::FileLock> LockWholeFolder(const fs::path& dir) {
  try {
    return std::make_unique<common::FileLock>(common::FileLock::For(dir),
                                               common::FileLock::Mode::kExclusive,
                                               "study folder " + dir.string());
  } catch (const common::FolderInUse& e) {
    const std::string shards = RunningShards(dir);
    if (shards.empty()) throw;
    throw common::FolderInUse(fmt::format("{}\nshards running in it:{}", e.what(), shards));
  }
}

}  // namespace

StudyFolder::StudyFolder(const Study& study, fs::path path, bool force,
                         std::optional<SampleRange> shard)
    : path_(std::move(path)),
      shard_(shard),
      range_(shard ? *shard : SampleRange{0, study.samples()}),
      samples_(study.samples()),
      keys_(study.keys().size()) {
  if (path_.filename().empty()) path_ = path_.parent_path();  // "dir/" -> "dir"
  if (range_.begin < 0 || range_.end > samples_ || range_.begin >= range_.end) {
    throw std::invalid_argument(fmt::format(
        "samples {}:{}: allowed A:B with 0 <= A < B <= {} (the study's samples)", range_.begin,
        range_.end, samples_));
  }
  const fs::path fingerprint = path_ / "fingerprint.txt";
  rows_path_ = path_ / (shard_ ? ShardRowsFile(*shard_) : std::string("runs.csv"));
  const fs::path& runs = rows_path_;
  const std::string expected = FingerprintText(study);

  if (path_.has_parent_path()) fs::create_directories(path_.parent_path());
  if (!shard_) {
    folder_lock_ = LockWholeFolder(path_);
    if (force && fs::exists(path_)) fs::remove_all(path_);
    if (fs::exists(path_)) {
      CheckStudyFolder(study, path_, "run it into another --out folder, or start afresh with --force");
    }
    fs::create_directories(path_);
  } else {
    folder_lock_ = std::make_unique<common::FileLock>(
        common::FileLock::For(path_), common::FileLock::Mode::kShared,
        "study folder " + path_.string());
    if (fs::exists(path_)) {
      CheckStudyFolder(study, path_,
                       "run the shards into another --out folder (--force with --shard "
                       "restarts one shard, not the folder)");
    }
    fs::create_directories(path_);
    shard_lock_ = std::make_unique<common::FileLock>(
        common::FileLock::For(runs), common::FileLock::Mode::kExclusive,
        fmt::format("shard {} of study folder {}", runs.filename().string(), path_.string()));
    if (force) fs::remove(runs);
  }
  // The fingerprint first: a folder with any other file of ours always has one. Shards
  // write the same bytes, each by an atomic rename, so they may race.
  if (!fs::exists(fingerprint)) common::WriteFileAtomically(fingerprint, expected);
  common::WriteFileAtomically(path_ / "study.toml", study.text());
  common::WriteFileAtomically(path_ / "scenario.toml", study.base().ToToml());
  const std::string header = CsvHeader(study);
  if (!fs::exists(runs)) common::WriteFileAtomically(runs, header);

  // Resume: keep every whole record, cut off a torn last one (a record ends with its line
  // break outside quotes: a message may hold quoted commas and line breaks).
  std::string text = ReadFile(runs);
  common::CsvCompleteRecords complete = common::ReadCompleteCsvRecords(text, runs.string());
  if (complete.length < text.size()) {
    if (::truncate(runs.c_str(), static_cast<off_t>(complete.length)) != 0) {
      FailErrno("cannot truncate", runs);
    }
    text.resize(complete.length);
  }
  if (complete.records.empty()) {  // killed before the header reached the disk: write it again
    common::WriteFileAtomically(runs, header);
    text = header;
    complete = common::ReadCompleteCsvRecords(text, runs.string());
  }
  const std::vector<common::CsvRecord>& records = complete.records;
  if (records.front().fields != HeaderFields(header)) {
    throw std::invalid_argument(fmt::format("{}: unexpected header '{}', expected '{}'",
                                            runs.string(), text.substr(0, text.find('\n')),
                                            header.substr(0, header.size() - 1)));
  }
  done_.assign(static_cast<size_t>(samples_), false);
  for (size_t i = 1; i < records.size(); ++i) {
    RunRow row;
    const int line = records[i].line;
    try {
      row = ParseRowFields(records[i].fields, keys_);
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: {}", runs.string(), line, e.what()));
    }
    if (row.sample < range_.begin || row.sample >= range_.end ||
        done_[static_cast<size_t>(row.sample)]) {
      throw std::runtime_error(fmt::format("{}:{}: sample {} is out of range or repeated",
                                           runs.string(), line, row.sample));
    }
    done_[static_cast<size_t>(row.sample)] = true;
    rows_.push_back(std::move(row));
  }
  resumed_ = static_cast<int64_t>(rows_.size());
  fd_ = ::open(runs.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) FailErrno("cannot open", runs);
  last_sync_ = SteadySeconds();
}

StudyFolder::~StudyFolder() {
  if (fd_ >= 0) {
    ::fsync(fd_);
    ::close(fd_);
  }
}

std::vector<RunRow> StudyFolder::Rows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rows_;
}

std::vector<int64_t> StudyFolder::Pending() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<int64_t> pending;
  for (int64_t k = range_.begin; k < range_.end; ++k) {
    if (!done_[static_cast<size_t>(k)]) pending.push_back(k);
  }
  return pending;
}

void StudyFolder::Append(const RunRow& row) {
  const std::string line = FormatRow(row);
  std::lock_guard<std::mutex> lock(mutex_);
  if (row.sample < range_.begin || row.sample >= range_.end ||
      done_[static_cast<size_t>(row.sample)]) {
    throw std::logic_error(fmt::format("sample {} appended twice or out of range", row.sample));
  }
  // One write(2) of the whole line: a kill leaves all of it or a prefix without newline.
  size_t written = 0;
  while (written < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + written, line.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      FailErrno("cannot append to", rows_path_);
    }
    written += static_cast<size_t>(n);
  }
  done_[static_cast<size_t>(row.sample)] = true;
  rows_.push_back(row);
  const double now = SteadySeconds();
  if (now - last_sync_ > kSyncInterval) {
    ::fsync(fd_);
    last_sync_ = now;
  }
}

void StudyFolder::Sync() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (::fsync(fd_) != 0) FailErrno("cannot fsync", rows_path_);
}

int AvailableCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void ParallelFor(int64_t count, int threads, const std::function<void(int64_t)>& fn) {
  if (threads <= 0) threads = AvailableCpus();
  if (threads == 1 || count <= 1) {
    for (int64_t i = 0; i < count; ++i) fn(i);
    return;
  }
  std::atomic<bool> stop{false};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  // One index per chunk: the assignment of indices to threads changes no number, since each
  // call owns its slot (and each study sample its generator).
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int64_t i = 0; i < count; ++i) {
    if (stop.load()) continue;
    try {
      fn(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      stop = true;
    }
  }
  if (failure) std::rethrow_exception(failure);
}

RunStats RunStudy(const Study& study, StudyFolder& folder, const RunOptions& options) {
  const std::vector<int64_t> pending = folder.Pending();
  const double start = SteadySeconds();
  std::atomic<int64_t> done{0};
  std::mutex progress_mutex;
  const int64_t total = static_cast<int64_t>(pending.size());
  const std::atomic<bool>* cancel = options.cancel;
  std::exception_ptr failure;
  try {
    ParallelFor(total, options.threads, [&](int64_t i) {
      if (cancel && cancel->load()) return;
      const RunRow row = RunSample(study, pending[static_cast<size_t>(i)], cancel);
      if (cancel && cancel->load()) return;  // possibly cut short: run it next time
      folder.Append(row);
      const int64_t finished = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(finished, total);
      }
    });
  } catch (...) {
    failure = std::current_exception();
  }
  folder.Sync();
  if (failure) std::rethrow_exception(failure);
  RunStats stats;
  stats.ran = done.load();
  stats.wall_time = SteadySeconds() - start;
  stats.cancelled = cancel && cancel->load();
  return stats;
}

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
    CheckStudyFolder(study, dir, "merge only folders of this study");
    locks.push_back(LockWholeFolder(dir));
  }

  const std::string header = CsvHeader(study);
  const std::vector<std::string> header_fields = HeaderFields(header);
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
      const std::string text = ReadFile(file);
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
          row = ParseRowFields(records[i].fields, keys);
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
