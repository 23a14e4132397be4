// One writer per result folder (docs/reliability.md, "One writer per folder"): a second
// `recap montecarlo` into a folder in use is refused with status 2 and the holder's host and
// pid, and the first one's runs.csv stays whole; a SIGKILLed holder leaves no lock behind;
// --wait-lock queues behind the holder instead; `recap simulate` takes the same lock. And
// `recap tune`, like `recap montecarlo`, tells a batch log how far it got.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "recap_process.h"

namespace recap::reliability {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kScenario = std::string(RECAP_SOURCE_DIR) + "/scenarios/paper-simulation.toml";

// A study of `samples` short runs (t_max = 30 s of simulated time).
fs::path WriteStudy(const fs::path& dir, int samples) {
  const fs::path path = dir / "lock.study.toml";
  WriteFile(path, "[study]\nscenario = \"" + kScenario +
                      "\"\nsamples = " + std::to_string(samples) +
                      "\nseed = 3\nset = [\"run.t_max=30\"]\n\n[distributions]\n"
                      "\"target.spin_deg_s\" = { dist = \"uniform\", min = 8, max = 12 }\n");
  return path;
}

std::string Hostname() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return host;
}

// The samples of runs.csv, each once: fails the test on a repeated sample or a torn line.
std::set<long> Samples(const fs::path& runs) {
  std::istringstream in(ReadFile(runs));
  std::string line;
  std::getline(in, line);  // header
  std::set<long> samples;
  while (std::getline(in, line)) {
    const long sample = std::stol(line.substr(0, line.find(',')));
    EXPECT_TRUE(samples.insert(sample).second) << "sample " << sample << " appears twice";
  }
  return samples;
}

// Waits (up to a minute) until `ready` holds; false if the time ran out.
template <typename Predicate>
bool WaitFor(Predicate ready) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// Stops `pid` (SIGSTOP) for the life of the object and lets it go on (SIGCONT) after: a
// stopped holder keeps its locks, so the other runs meet it holding them however fast its
// samples are and however loaded the machine is.
class Paused {
 public:
  explicit Paused(pid_t pid) : pid_(pid) {
    kill(pid_, SIGSTOP);
    int status = 0;
    waitpid(pid_, &status, WUNTRACED);  // returns once it has stopped
  }
  ~Paused() { kill(pid_, SIGCONT); }
  Paused(const Paused&) = delete;
  Paused& operator=(const Paused&) = delete;

 private:
  pid_t pid_;
};

// The lock file beside `folder` names a holder (the lock is taken and described).
bool HolderRecorded(const fs::path& folder) {
  std::string name = ".";
  name += folder.filename().string();
  name += ".lock";
  const fs::path lock = folder.parent_path() / name;
  return ReadFile(lock).find("pid ") != std::string::npos;
}

// `recap montecarlo` over a study of `samples` runs written in dir, into dir/out with one
// thread, started in the background (stderr to dir/err_file), once it holds out's lock and
// has written the folder's fingerprint.
struct Holder {
  fs::path study;
  pid_t pid;
  bool holds_lock;  // false: the lock file did not name it within a minute
};

Holder StartHolder(const fs::path& dir, int samples, const std::string& err_file) {
  const fs::path study = WriteStudy(dir, samples);
  const pid_t pid = StartRecap({"montecarlo", study.string(), "--out", "out", "--threads", "1"},
                               dir, dir / err_file);
  return {study, pid, WaitFor([&] {
            return HolderRecorded(dir / "out") && fs::exists(dir / "out" / "fingerprint.txt");
          })};
}

TEST(FolderLock, SecondStudyRunIntoAFolderInUseIsRefusedAndRunsCsvStaysWhole) {
  const fs::path dir = FreshDirectory("lock_refused");
  const int samples = 20;
  const auto [study, first, holds_lock] = StartHolder(dir, samples, "first.err");
  ASSERT_TRUE(holds_lock);

  const Outcome second = [&] {
    const Paused holder(first);
    return RunRecap({"montecarlo", study.string(), "--out", "out", "--threads", "1"}, dir);
  }();
  EXPECT_EQ(second.status, 2) << second.err;
  EXPECT_THAT(second.err, HasSubstr("study folder out is in use by host " + Hostname()));
  EXPECT_THAT(second.err, HasSubstr("pid " + std::to_string(first) + ", since "));
  EXPECT_THAT(second.err, HasSubstr("--wait-lock"));

  ASSERT_EQ(WaitStatus(first), 0) << ReadFile(dir / "first.err");
  // Every sample exactly once: the refused run appended nothing.
  EXPECT_EQ(Samples(dir / "out" / "runs.csv").size(), static_cast<size_t>(samples));
  const std::string csv = ReadFile(dir / "out" / "runs.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), samples + 1);
}

TEST(FolderLock, SigkilledHolderDoesNotBlockTheNextRun) {
  const fs::path dir = FreshDirectory("lock_sigkill");
  const int samples = 12;  // about 0.5 s: killed long before its end
  const auto [study, holder, holds_lock] = StartHolder(dir, samples, "holder.err");
  ASSERT_TRUE(holds_lock);
  kill(holder, SIGKILL);
  ASSERT_EQ(WaitStatus(holder), 128 + SIGKILL);
  // The lock file stays (with the dead holder's line): it must not matter.
  ASSERT_TRUE(fs::exists(dir / ".out.lock"));

  const Outcome next = RunRecap({"montecarlo", study.string(), "--out", "out"}, dir);
  ASSERT_EQ(next.status, 0) << next.err;
  EXPECT_EQ(Samples(dir / "out" / "runs.csv").size(), static_cast<size_t>(samples));
  EXPECT_TRUE(fs::exists(dir / "out" / "summary.json"));
}

TEST(FolderLock, WaitLockQueuesBehindTheHolderAndThenResumes) {
  const fs::path dir = FreshDirectory("lock_wait");
  const int samples = 16;
  const auto [study, first, holds_lock] = StartHolder(dir, samples, "first.err");
  ASSERT_TRUE(holds_lock);
  pid_t second = 0;
  {
    const Paused holder(first);
    second = StartRecap({"montecarlo", study.string(), "--out", "out", "--wait-lock"}, dir,
                        dir / "second.err");
    EXPECT_TRUE(WaitFor([&] {
      return ReadFile(dir / "second.err").find("waiting for study folder out, in use by host") !=
             std::string::npos;
    }));
  }
  EXPECT_EQ(WaitStatus(second), 0) << ReadFile(dir / "second.err");
  EXPECT_EQ(WaitStatus(first), 0);
  // The second started only after the first had finished every sample: nothing left to run.
  EXPECT_EQ(Samples(dir / "out" / "runs.csv").size(), static_cast<size_t>(samples));
}

TEST(FolderLock, SimulateRefusesAnOutputFolderAnotherProcessHoldsOrWaitsWithRecapWaitLock) {
  const fs::path dir = FreshDirectory("lock_simulate");
  // Another process's lock, as recap takes it: flock on .NAME.lock with its holder line.
  const int fd = open((dir / ".paper.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string line = "host elsewhere, pid 4242, since 2026-01-01 00:00:00 UTC: recap tune\n";
  ASSERT_EQ(write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));

  const Outcome refused = RunRecap({"simulate", kScenario, "--out", "paper", "--quiet"}, dir);
  EXPECT_EQ(refused.status, 2);
  EXPECT_THAT(refused.err,
              HasSubstr("output folder 'paper' is in use by host elsewhere, pid 4242"));
  EXPECT_FALSE(fs::exists(dir / "paper"));

  // RECAP_WAIT_LOCK=1 (any command): it waits, and runs once the holder ends.
  setenv("RECAP_WAIT_LOCK", "1", 1);
  const pid_t waiting =
      StartRecap({"simulate", kScenario, "--out", "paper", "--quiet", "--set", "run.t_max=5"}, dir,
                 dir / "waiting.err");
  unsetenv("RECAP_WAIT_LOCK");
  EXPECT_TRUE(WaitFor([&] {
    return ReadFile(dir / "waiting.err")
               .find(
                   "recap: waiting for output folder 'paper', in use by "
                   "host elsewhere") != std::string::npos;
  }));
  EXPECT_FALSE(fs::exists(dir / "paper"));
  close(fd);  // the holder ends
  EXPECT_EQ(WaitStatus(waiting), 0) << ReadFile(dir / "waiting.err");
  EXPECT_TRUE(fs::exists(dir / "paper" / "summary.json"));
  EXPECT_FALSE(fs::exists(dir / ".paper.lock")) << "the last holder removes the lock file";
}

TEST(FolderLock, ShardsRunSideBySideButNeverTwiceNorBesideAWholeRunOrAMerge) {
  const fs::path dir = FreshDirectory("lock_shards");
  const fs::path study = WriteStudy(dir, 16);
  const pid_t first =
      StartRecap({"montecarlo", study.string(), "--out", "out", "--shard", "1/2", "--threads", "1"},
                 dir, dir / "first.err");
  ASSERT_TRUE(WaitFor([&] {
    return ReadFile(dir / "out" / ".runs.samples-0-8.csv.lock").find("pid ") != std::string::npos;
  }));
  // And its set-up done (the folder's fingerprint, a first row), so that what the others
  // meet is a shard at work, not one still making its folder.
  ASSERT_TRUE(WaitFor([&] {
    return fs::exists(dir / "out" / "fingerprint.txt") &&
           Samples(dir / "out" / "runs.samples-0-8.csv").size() >= 1;
  }));
  std::optional<Paused> holder;
  holder.emplace(first);
  const Outcome again = RunRecap(
      {"montecarlo", study.string(), "--out", "out", "--shard", "1/2", "--threads", "1"}, dir);
  EXPECT_EQ(again.status, 2);
  EXPECT_THAT(again.err, HasSubstr("shard runs.samples-0-8.csv of study folder out is in use by "
                                   "host " +
                                   Hostname() + ", pid " + std::to_string(first)));
  const Outcome whole = RunRecap({"montecarlo", study.string(), "--out", "out"}, dir);
  EXPECT_EQ(whole.status, 2);
  EXPECT_THAT(whole.err, HasSubstr("shards running in it:"));
  EXPECT_THAT(whole.err, HasSubstr("runs.samples-0-8.csv: host " + Hostname()));
  const Outcome merge = RunRecap({"montecarlo", study.string(), "--out", "out", "--merge"}, dir);
  EXPECT_EQ(merge.status, 2);
  EXPECT_THAT(merge.err, HasSubstr("shards running in it:"));
  // The other shard runs beside the first one.
  const Outcome other = RunRecap(
      {"montecarlo", study.string(), "--out", "out", "--shard", "2/2", "--threads", "1"}, dir);
  EXPECT_EQ(other.status, 0) << other.err;
  holder.reset();
  ASSERT_EQ(WaitStatus(first), 0) << ReadFile(dir / "first.err");
  EXPECT_EQ(Samples(dir / "out" / "runs.samples-0-8.csv"),
            (std::set<long>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(Samples(dir / "out" / "runs.samples-8-16.csv").size(), 8u);
  EXPECT_FALSE(fs::exists(dir / "out" / "runs.csv")) << "the refused runs wrote nothing";
  // Every holder has ended: no lock file is left.
  EXPECT_FALSE(fs::exists(dir / ".out.lock"));
  EXPECT_FALSE(fs::exists(dir / "out" / ".runs.samples-0-8.csv.lock"));
  const Outcome merged = RunRecap({"montecarlo", study.string(), "--out", "out", "--merge"}, dir);
  EXPECT_EQ(merged.status, 0) << merged.err;
  EXPECT_EQ(Samples(dir / "out" / "runs.csv").size(), 16u);
}

TEST(BatchLog, TuneWritesPlainProgressLinesWhenStderrIsAFile) {
  const fs::path dir = FreshDirectory("tune_progress");
  // Short evaluations (every run faults within 50 steps); a line after every one.
  const Outcome run = RunRecap(
      {"tune", kScenario, "--set", "contact.stiffness=1e12", "--set", "integrator.max_steps=50",
       "--max-evals", "3", "--threads", "1", "--out", "t", "--progress-interval", "0.000001"},
      dir);
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("recap tune: 1/3 evaluations (33.3%), "));
  EXPECT_THAT(run.err, HasSubstr("ETA"));
  EXPECT_THAT(run.err, HasSubstr("best "));
  EXPECT_EQ(run.err.find('\r'), std::string::npos) << "no terminal redraws in a log";
}

}  // namespace
}  // namespace recap::reliability
