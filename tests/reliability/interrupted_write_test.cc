// A kill during the write (SIGKILL: no handler, no clean-up) leaves the result folder either
// as the previous complete result or absent, never a mixture (docs/reliability.md). Each test
// runs the real recap, kills it at several points spread over its run time (seeded, so the
// kill times are the same on every run of the test) and at the moment its staging folder
// appears, and then checks what is under the final name.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "recap_process.h"

namespace recap::reliability {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Every file of a complete result is whole: JSON parses, a CSV has a header and every row
// has the header's number of fields and ends with a newline.
void ExpectWholeFiles(const fs::path& dir, const std::set<std::string>& expected_files) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    names.insert(entry.path().filename().string());
  }
  EXPECT_EQ(names, expected_files) << dir;
  for (const std::string& name : names) {
    const std::string text = ReadFile(dir / name);
    if (name.ends_with(".json")) {
      EXPECT_TRUE(nlohmann::json::accept(text)) << name << " is not whole JSON";
    } else if (name.ends_with(".csv")) {
      ASSERT_FALSE(text.empty()) << name;
      EXPECT_EQ(text.back(), '\n') << name << " ends mid-line";
      std::istringstream lines(text);
      std::string line;
      std::getline(lines, line);
      const auto fields = std::count(line.begin(), line.end(), ',');
      int row = 1;
      while (std::getline(lines, line)) {
        ++row;
        if (line.empty() || line[0] == '#') continue;
        ASSERT_EQ(std::count(line.begin(), line.end(), ','), fields) << name << " row " << row;
      }
    }
  }
}

bool StagingExists(const fs::path& parent, const std::string& name) {
  for (const auto& entry : fs::directory_iterator(parent)) {
    if (entry.path().filename().string().starts_with("." + name + ".staging-")) return true;
  }
  return false;
}

// Starts recap and kills it `delay` after the start or, with delay < 0, as soon as the
// staging folder of `out` appears. Returns the exit status (137 when killed).
int RunAndKill(const std::vector<std::string>& args, const fs::path& cwd, const std::string& out,
               std::chrono::microseconds delay) {
  const pid_t pid = StartRecap(args, cwd, cwd / "stderr.txt");
  const auto start = Clock::now();
  while (true) {
    int status = 0;
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    const bool due = delay.count() >= 0 ? Clock::now() - start >= delay : StagingExists(cwd, out);
    if (due || Clock::now() - start > std::chrono::seconds(120)) {
      kill(pid, SIGKILL);
      return WaitStatus(pid);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

void CheckKillsLeaveWholeResults(const std::string& test_name, std::vector<std::string> args,
                                 const std::set<std::string>& files) {
  const fs::path dir = FreshDirectory("interrupted/" + test_name);
  args.insert(args.end(), {"--out", "D", "--quiet"});
  // A first, uninterrupted run: its duration spreads the kill times, its files are the
  // "previous complete result" of the --force runs.
  const auto start = Clock::now();
  ASSERT_EQ(RunRecap(args, dir).status, 0) << ReadFile(dir / "stderr.txt");
  const auto full = std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start);
  ExpectWholeFiles(dir / "D", files);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> when(0.0, 1.2);
  std::vector<std::chrono::microseconds> delays = {std::chrono::microseconds(-1)};
  for (int k = 0; k < 6; ++k) {
    delays.push_back(std::chrono::microseconds(static_cast<int64_t>(when(rng) * full.count())));
  }
  std::vector<std::string> force = args;
  force.push_back("--force");
  for (const auto delay : delays) {
    SCOPED_TRACE("kill after " + std::to_string(delay.count()) + " us of " +
                 std::to_string(full.count()));
    // Replacing with --force: the previous (or the new) complete result, never less.
    RunAndKill(force, dir, "D", delay);
    ASSERT_TRUE(fs::exists(dir / "D"));
    ExpectWholeFiles(dir / "D", files);
    // A first write: a complete result or none.
    fs::remove_all(dir / "fresh");
    std::vector<std::string> fresh = args;
    fresh[fresh.size() - 2] = "fresh";
    RunAndKill(fresh, dir, "fresh", delay);
    if (fs::exists(dir / "fresh")) ExpectWholeFiles(dir / "fresh", files);
  }
}

TEST(InterruptedWrite, KilledSimulateLeavesThePreviousResultOrNone) {
  CheckKillsLeaveWholeResults(
      "simulate", {"simulate", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml"},
      {"summary.json", "timeseries.csv", "events.csv", "scenario.toml"});
}

TEST(InterruptedWrite, KilledTuneLeavesThePreviousResultOrNone) {
  CheckKillsLeaveWholeResults("tune",
                              {"tune", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml",
                               "--max-evals", "4", "--threads", "1"},
                              {"tune.json", "history.csv", "tuned.toml"});
}

// A stop asked for by Ctrl-C (SIGINT) or a batch system (SIGTERM) ends a tuning run cleanly:
// the best point so far in whole files, marked interrupted, exit status 0 (docs/tuning.md).
class StoppedTune : public ::testing::TestWithParam<int> {};

TEST_P(StoppedTune, WritesTheBestPointSoFarMarkedInterrupted) {
  const int signal_number = GetParam();
  const fs::path dir = FreshDirectory("stopped_tune_" + std::to_string(signal_number));
  const pid_t pid = StartRecap({"tune", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml",
                                "--params", "theta_h", "--max-evals", "100000", "--threads",
                                "1", "--out", "tune", "--progress-interval", "0.001"},
                               dir, dir / "stderr.txt");
  // The signal comes after the first finished evaluation, whatever the machine's speed (a
  // sanitizer build on a loaded machine needs more than a second for one): its progress line
  // "recap tune: N/100000 evaluations" with N >= 1.
  const std::regex finished(R"(recap tune: [1-9][0-9]*/)");
  const auto start = Clock::now();
  while (!std::regex_search(ReadFile(dir / "stderr.txt"), finished) &&
         Clock::now() - start < std::chrono::seconds(120)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, signal_number);
  EXPECT_EQ(WaitStatus(pid), 0) << ReadFile(dir / "stderr.txt");
  ExpectWholeFiles(dir / "tune", {"tune.json", "history.csv", "tuned.toml"});
  const auto tune = nlohmann::json::parse(ReadFile(dir / "tune" / "tune.json"));
  EXPECT_EQ(tune["status"], "interrupted");
  EXPECT_GE(tune["evaluations"].get<int>(), 1);
}

INSTANTIATE_TEST_SUITE_P(Signals, StoppedTune, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& info) {
                           return info.param == SIGINT ? std::string("Sigint")
                                                       : std::string("Sigterm");
                         });

}  // namespace
}  // namespace recap::reliability
