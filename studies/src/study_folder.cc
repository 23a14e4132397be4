// A study's result folder (runner.h): its checks and locks, the resume of its rows file and
// the append of each finished row.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/output.h"
#include "runner_internal.h"

namespace recap::studies {
namespace fs = std::filesystem;
using internal::FailErrno;
using internal::ReadFile;
using internal::SteadySeconds;
namespace {

constexpr double kSyncInterval = 2.0;  // [s] between fsyncs of runs.csv

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string FingerprintText(const Study& study) {
  std::string text;
  for (const std::string& line : study.Fingerprint()) text += line + "\n";
  return text;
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

}  // namespace

namespace internal {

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

void CheckStudyFolder(const Study& study, const fs::path& dir, const std::string& remedy) {
  const fs::path fingerprint = dir / "fingerprint.txt";
  if (!fs::is_directory(dir)) {
    throw std::invalid_argument(dir.string() + " exists and is not a folder");
  }
  if (!fs::exists(fingerprint)) {
    // Hidden files only (our locks, or the temporary files of a shard that is creating the
    // folder at this moment): an empty folder as far as results go.
    bool only_hidden = true;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().filename().string().front() != '.') only_hidden = false;
    }
    if (only_hidden) return;
    // A shard that creates the folder writes its fingerprint before any other visible file,
    // so a visible file means the fingerprint was there before it: look again, after the
    // listing, or a rival shard's files written between the first look and the listing
    // would refuse a folder that is the study's own.
    if (!fs::exists(fingerprint)) {
      throw std::invalid_argument(fmt::format(
          "{} is not a study result folder (no fingerprint.txt): {}", dir.string(), remedy));
    }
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

}  // namespace internal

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
    folder_lock_ = internal::LockWholeFolder(path_);
    if (force && fs::exists(path_)) fs::remove_all(path_);
    if (fs::exists(path_)) {
      internal::CheckStudyFolder(study, path_,
                                 "run it into another --out folder, or start afresh with --force");
    }
    fs::create_directories(path_);
  } else {
    folder_lock_ = std::make_unique<common::FileLock>(
        common::FileLock::For(path_), common::FileLock::Mode::kShared,
        "study folder " + path_.string());
    if (fs::exists(path_)) {
      internal::CheckStudyFolder(study, path_,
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
  if (records.front().fields != internal::HeaderFields(header)) {
    throw std::invalid_argument(fmt::format("{}: unexpected header '{}', expected '{}'",
                                            runs.string(), text.substr(0, text.find('\n')),
                                            header.substr(0, header.size() - 1)));
  }
  done_.assign(static_cast<size_t>(samples_), false);
  for (size_t i = 1; i < records.size(); ++i) {
    RunRow row;
    const int line = records[i].line;
    try {
      row = internal::ParseRowFields(records[i].fields, keys_);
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

}  // namespace recap::studies
