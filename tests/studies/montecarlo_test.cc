// `recap montecarlo` run as a user runs it: the same runs.csv for any number of threads,
// MPI ranks or shards, no lost or repeated sample after SIGKILL and resume, a changed study
// refused, the nominal run reproduced by a study without spread, any sample replayed alone by
// `recap simulate --study S --sample K`, the thread count taken from the CPU affinity and
// the batch environment, and progress lines in a log.
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kScenario = std::string(RECAP_SOURCE_DIR) + "/scenarios/paper-simulation.toml";

struct Outcome {
  int status = -1;  // exit status, or 128 + signal
  std::string out, err;
};

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A fresh folder per test under the GoogleTest temporary directory.
fs::path TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(::testing::TempDir()) /
                       (std::string("recap_mc_") + info->name() + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Starts `argv` with stdout and stderr into files in `dir`; returns the pid.
pid_t Spawn(const std::vector<std::string>& args, const fs::path& dir) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> storage = args;
  std::vector<char*> argv;
  for (std::string& arg : storage) argv.push_back(arg.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) throw std::runtime_error("posix_spawn " + args[0] + ": " + std::strerror(error));
  return pid;
}

int Wait(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

Outcome RunProgram(std::vector<std::string> args, const fs::path& dir) {
  const fs::path logs = dir / "logs";
  fs::create_directories(logs);
  Outcome o;
  o.status = Wait(Spawn(args, logs));
  o.out = ReadFile(logs / "stdout.txt");
  o.err = ReadFile(logs / "stderr.txt");
  return o;
}

Outcome Recap(std::vector<std::string> args, const fs::path& dir) {
  args.insert(args.begin(), RECAP_EXECUTABLE);
  return RunProgram(args, dir);
}

// A short study around the paper's simulation: a few samples, some captured by t_max = 50 s
// (nominal t_c = 45.4 s), some not.
fs::path WriteStudy(const fs::path& dir, int samples, int seed = 11,
                    const std::string& name = "short.study.toml") {
  const fs::path path = dir / name;
  WriteFile(path, "[study]\nscenario = \"" + kScenario + "\"\nsamples = " +
                      std::to_string(samples) + "\nseed = " + std::to_string(seed) +
                      "\nset = [\"run.t_max=50\"]\n\n[distributions]\n"
                      "\"target.spin_deg_s\" = { dist = \"uniform\", min = 8, max = 12 }\n"
                      "\"target.offset\" = { dist = \"normal\", mean = 0.02, sd = 0.005 }\n"
                      "\"contact.friction\" = { dist = \"uniform\", min = 0.05, max = 0.15 }\n");
  return path;
}

// A rows file's rows by sample, wall_time_s (the last column) cut off.
std::map<long, std::string> RowsOf(const fs::path& file) {
  std::istringstream in(ReadFile(file));
  std::string line;
  std::getline(in, line);  // header
  std::map<long, std::string> rows;
  while (std::getline(in, line)) {
    const long sample = std::stol(line.substr(0, line.find(',')));
    EXPECT_EQ(rows.count(sample), 0u) << "sample " << sample << " appears twice";
    rows[sample] = line.substr(0, line.rfind(','));
  }
  return rows;
}

// runs.csv rows by sample, wall_time_s cut off.
std::map<long, std::string> Rows(const fs::path& out) { return RowsOf(out / "runs.csv"); }

// A file with its last column (wall_time_s) cut off every line.
std::string WithoutLastColumn(const std::string& text) {
  std::istringstream in(text);
  std::string out;
  for (std::string line; std::getline(in, line);) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

// The header and the rows sorted by sample: what a merge must write, wall times aside.
std::string SortedRunsCsv(const fs::path& out) {
  std::istringstream in(ReadFile(out / "runs.csv"));
  std::string header;
  std::getline(in, header);
  std::map<long, std::string> rows;
  for (std::string line; std::getline(in, line);) rows[std::stol(line)] = line;
  std::string text = header + "\n";
  for (const auto& [sample, line] : rows) text += line + "\n";
  return text;
}

// Sets environment variables for the processes a test starts; restores them at the end.
class ScopedEnvironment {
 public:
  void Set(const std::string& name, const std::string& value) {
    Save(name);
    setenv(name.c_str(), value.c_str(), 1);
  }
  void Unset(const std::string& name) {
    Save(name);
    unsetenv(name.c_str());
  }
  ~ScopedEnvironment() {
    for (const auto& [name, value] : saved_) {
      if (value) {
        setenv(name.c_str(), value->c_str(), 1);
      } else {
        unsetenv(name.c_str());
      }
    }
  }

 private:
  void Save(const std::string& name) {
    if (saved_.count(name)) return;
    const char* value = std::getenv(name.c_str());
    saved_[name] = value ? std::optional<std::string>(value) : std::nullopt;
  }
  std::map<std::string, std::optional<std::string>> saved_;
};

std::vector<std::string> Fields(const std::string& row) {
  std::vector<std::string> fields;
  std::istringstream in(row);
  for (std::string f; std::getline(in, f, ',');) fields.push_back(f);
  return fields;
}

// The field of `row` under `column` of runs.csv's header.
std::string Field(const fs::path& out, const std::string& row, const std::string& column) {
  std::istringstream in(ReadFile(out / "runs.csv"));
  std::string header;
  std::getline(in, header);
  const std::vector<std::string> names = Fields(header), values = Fields(row);
  const auto it = std::find(names.begin(), names.end(), column);
  if (it == names.end()) throw std::runtime_error("no column " + column);
  return values.at(static_cast<size_t>(it - names.begin()));
}

// The metrics a row shares with summary.json of `recap simulate`, compared exactly: both
// files write shortest round-trip numbers.
void ExpectRowEqualsSimulation(const fs::path& out, const std::string& row,
                               const nlohmann::json& summary) {
  EXPECT_EQ(Field(out, row, "outcome"), summary["outcome"].get<std::string>());
  EXPECT_EQ(std::stod(Field(out, row, "capture_time_s")), summary["capture_time_s"].get<double>());
  EXPECT_EQ(std::stod(Field(out, row, "end_time_s")), summary["end_time_s"].get<double>());
  // The same names in both files (planner/metrics.h).
  EXPECT_EQ(std::stoi(Field(out, row, "impacts_arm_1")), summary["impacts_arm_1"].get<int>());
  EXPECT_EQ(std::stoi(Field(out, row, "impacts_arm_2")), summary["impacts_arm_2"].get<int>());
  for (const char* key : {"peak_contact_force_N", "peak_joint_torque_Nm", "final_target_spin_deg_s",
                          "energy_dissipated_J"}) {
    EXPECT_EQ(std::stod(Field(out, row, key)), summary[key].get<double>()) << key;
  }
  for (const char* key : {"momentum_drift_linear", "momentum_drift_angular"})
    EXPECT_EQ(std::stod(Field(out, row, key)), summary[key].get<double>()) << key;
}

TEST(MonteCarlo, RunsCsvIsTheSameForOneAndTwoThreads) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 6);
  const Outcome one = Recap({"montecarlo", study.string(), "--threads", "1", "--out",
                             (dir / "one").string()}, dir);
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(one.err.find('\r'), std::string::npos) << "no terminal redraws in a log";
  EXPECT_THAT(one.out, HasSubstr("6 samples run in"));
  const Outcome two = Recap({"montecarlo", study.string(), "--threads", "2", "--out",
                             (dir / "two").string()}, dir);
  ASSERT_EQ(two.status, 0) << two.err;
  const auto rows = Rows(dir / "one");
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(Rows(dir / "two"), rows);
  EXPECT_EQ(ReadFile(dir / "two" / "summary.json"), ReadFile(dir / "one" / "summary.json"));
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(dir / "one" / "summary.json"));
  EXPECT_EQ(summary["finished"].get<int>(), 6);
}

TEST(MonteCarlo, MpiRunEqualsTheThreadedRun) {
  const std::string mpiexec = RECAP_MPIEXEC;
  if (mpiexec.empty() || access(mpiexec.c_str(), X_OK) != 0) {
    GTEST_SKIP() << "built without MPI or mpirun not found";
  }
  // Open MPI as root in a container (DEPENDENCIES.md pitfall 10).
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  setenv("OMPI_MCA_btl", "self,vader", 1);
  setenv("OMPI_MCA_btl_vader_single_copy_mechanism", "none", 1);
  setenv("OPENBLAS_NUM_THREADS", "1", 1);
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 5);
  const Outcome threaded = Recap({"montecarlo", study.string(), "--threads", "2", "--out",
                                  (dir / "threads").string()}, dir);
  ASSERT_EQ(threaded.status, 0) << threaded.err;
  const Outcome mpi =
      RunProgram({mpiexec, "-np", "2", "--oversubscribe", RECAP_EXECUTABLE, "montecarlo", "--mpi",
                  study.string(), "--out", (dir / "mpi").string()},
                 dir);
  ASSERT_EQ(mpi.status, 0) << mpi.out << mpi.err;
  EXPECT_EQ(Rows(dir / "mpi"), Rows(dir / "threads"));
  EXPECT_EQ(ReadFile(dir / "mpi" / "summary.json"), ReadFile(dir / "threads" / "summary.json"));
}

TEST(MonteCarlo, SigkillMidwayThenResumeGivesEverySampleOnceAndUnchanged) {
  const fs::path dir = TestDir();
  const int samples = 24;  // about 0.5 s on 2 threads in Release; some 20 are left at the kill
  const fs::path study = WriteStudy(dir, samples);
  const Outcome reference = Recap({"montecarlo", study.string(), "--out",
                                   (dir / "reference").string()}, dir);
  ASSERT_EQ(reference.status, 0) << reference.err;

  const fs::path out = dir / "killed";
  const pid_t pid = Spawn({RECAP_EXECUTABLE, "montecarlo", study.string(), "--threads", "2",
                           "--out", out.string()},
                          dir);
  // Kill it once a few rows are written, well before it ends.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  size_t rows_seen = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    rows_seen = Rows(out).size();
    if (rows_seen >= 3) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  EXPECT_EQ(Wait(pid), 128 + SIGKILL);
  const size_t survived = Rows(out).size();
  ASSERT_GE(survived, 3u);
  ASSERT_LT(survived, static_cast<size_t>(samples)) << "the run ended before the kill";
  // What a kill inside write(2) could leave: the start of a row without its newline.
  {
    std::ofstream torn(out / "runs.csv", std::ios::app | std::ios::binary);
    torn << "11,1234,9.5,0.0";
  }

  const Outcome resumed = Recap({"montecarlo", study.string(), "--out", out.string()}, dir);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_THAT(resumed.out, HasSubstr(std::to_string(survived) + " resumed from the folder"));
  const auto rows = Rows(out);
  EXPECT_EQ(rows.size(), static_cast<size_t>(samples));
  EXPECT_EQ(rows, Rows(dir / "reference"));
  EXPECT_EQ(ReadFile(out / "summary.json"), ReadFile(dir / "reference" / "summary.json"));
  const std::string csv = ReadFile(out / "runs.csv");
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), samples + 1);

  // Running a finished study again runs nothing and changes nothing.
  const Outcome again = Recap({"montecarlo", study.string(), "--out", out.string()}, dir);
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_THAT(again.out, HasSubstr("0 samples run"));
  EXPECT_EQ(ReadFile(out / "runs.csv"), csv);
}

TEST(MonteCarlo, RefusesAFolderStartedByAChangedStudy) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 1, 11);
  const fs::path out = dir / "out";
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", out.string()}, dir).status, 0);
  WriteStudy(dir, 1, 12);  // the same file, another seed
  const Outcome changed = Recap({"montecarlo", study.string(), "--out", out.string()}, dir);
  EXPECT_EQ(changed.status, 2);
  EXPECT_THAT(changed.err, HasSubstr("was started by a different study"));
  EXPECT_THAT(changed.err, HasSubstr("folder: study.seed = 11"));
  EXPECT_THAT(changed.err, HasSubstr("now:    study.seed = 12"));
  EXPECT_THAT(changed.err, HasSubstr("--force"));
  // --force starts afresh.
  EXPECT_EQ(Recap({"montecarlo", study.string(), "--out", out.string(), "--force"}, dir).status,
            0);
  EXPECT_EQ(Rows(out).size(), 1u);
}

// A shard may start in a folder that holds only hidden files (the locks and temporary files
// of shards creating it at that moment), never in one with other files and no fingerprint.
TEST(MonteCarlo, AShardRefusesAFolderOfOtherFilesAndJoinsOneOfHiddenFilesOnly) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 2, 11);
  const fs::path foreign = dir / "foreign";
  fs::create_directories(foreign);
  WriteFile(foreign / "notes.txt", "mine\n");
  const Outcome refused =
      Recap({"montecarlo", study.string(), "--out", foreign.string(), "--shard", "1/2"}, dir);
  EXPECT_EQ(refused.status, 2);
  EXPECT_THAT(refused.err, HasSubstr("is not a study result folder (no fingerprint.txt)"));
  EXPECT_FALSE(fs::exists(foreign / "fingerprint.txt"));

  const fs::path starting = dir / "starting";
  fs::create_directories(starting);
  WriteFile(starting / ".fingerprint.txt.tmp-1", "half written by a rival shard\n");
  const Outcome joined =
      Recap({"montecarlo", study.string(), "--out", starting.string(), "--shard", "1/2"}, dir);
  EXPECT_EQ(joined.status, 0) << joined.err;
  EXPECT_TRUE(fs::exists(starting / "fingerprint.txt"));
}

TEST(MonteCarlo, StudyWithoutSpreadReproducesTheNominalRun) {
  const fs::path dir = TestDir();
  const fs::path study = dir / "nominal.study.toml";
  // The nominal values of scenarios/paper-simulation.toml, with every distribution's spread
  // at zero.
  WriteFile(study, "[study]\nscenario = \"" + kScenario + "\"\nsamples = 2\nseed = 5\n\n"
                   "[distributions]\n"
                   "\"target.mass\" = { dist = \"normal\", mean = 50, sd = 0 }\n"
                   "\"target.offset\" = { dist = \"uniform\", min = 0.02, max = 0.02 }\n"
                   "\"contact.damping\" = { dist = \"truncated-normal\", mean = 6, sd = 0, "
                   "min = 0, max = 12 }\n"
                   "\"contact.friction\" = { dist = \"choice\", values = [0.1] }\n");
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", (dir / "mc").string()}, dir).status, 0);
  const Outcome nominal =
      Recap({"simulate", kScenario, "--out", (dir / "nominal").string(), "--quiet"}, dir);
  ASSERT_EQ(nominal.status, 0) << nominal.err;
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(dir / "nominal" / "summary.json"));
  ASSERT_EQ(summary["outcome"], "CAPTURED");
  const auto rows = Rows(dir / "mc");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& [sample, row] : rows) ExpectRowEqualsSimulation(dir / "mc", row, summary);
  const nlohmann::json mc = nlohmann::json::parse(ReadFile(dir / "mc" / "summary.json"));
  EXPECT_EQ(mc["success"]["rate"].get<double>(), 1.0);
  EXPECT_EQ(mc["capture_time_s"]["p99"].get<double>(), summary["capture_time_s"].get<double>());
}

TEST(MonteCarlo, SimulateReplaysOneSampleOfTheStudy) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 4);
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", (dir / "mc").string()}, dir).status, 0);
  const Outcome replay = Recap({"simulate", "--study", study.string(), "--sample", "2", "--out",
                                (dir / "replay").string(), "--quiet"},
                               dir);
  ASSERT_EQ(replay.status, 0) << replay.err;
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(dir / "replay" / "summary.json"));
  ExpectRowEqualsSimulation(dir / "mc", Rows(dir / "mc").at(2), summary);
  // The replayed scenario holds the sample's drawn values.
  EXPECT_EQ(summary["scenario"]["target"]["offset"].get<double>(),
            std::stod(Field(dir / "mc", Rows(dir / "mc").at(2), "target.offset")));
  const Outcome out_of_range =
      Recap({"simulate", "--study", study.string(), "--sample", "4", "--quiet"}, dir);
  EXPECT_EQ(out_of_range.status, 2);
  EXPECT_THAT(out_of_range.err, HasSubstr("--sample 4 is not a sample of"));
}

// --error-estimate N: N samples spread over the study run again at a hundredth of their
// tolerances, after a whole-study run or a merge; the runs it judges are runs.csv's.
TEST(MonteCarlo, ErrorEstimateRerunsSamplesAtAHundredthOfTheirTolerances) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 4);
  const fs::path mc = dir / "mc";
  const Outcome run = Recap({"montecarlo", study.string(), "--out", mc.string(), "--threads", "2",
                             "--error-estimate", "2"},
                            dir);
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("integration error: 2 samples run again"));
  // Samples 1 and 3: the middles of two equal blocks of 4.
  std::istringstream csv(ReadFile(mc / "error_estimate.csv"));
  std::string header, line;
  std::getline(csv, header);
  const std::vector<std::string> names = Fields(header);
  const auto at = [&](const std::vector<std::string>& f, const std::string& name) {
    return f.at(static_cast<size_t>(std::find(names.begin(), names.end(), name) - names.begin()));
  };
  const auto rows = Rows(mc);
  std::vector<long> seen;
  while (std::getline(csv, line)) {
    const std::vector<std::string> f = Fields(line);
    const long sample = std::stol(f[0]);
    seen.push_back(sample);
    EXPECT_EQ(at(f, "outcome"), Field(mc, rows.at(sample), "outcome"));
    if (at(f, "outcome") == "CAPTURED") {
      EXPECT_EQ(std::stod(at(f, "capture_time_s")),
                std::stod(Field(mc, rows.at(sample), "capture_time_s")));
    }
    EXPECT_EQ(std::stod(at(f, "reference_rtol")), std::stod(at(f, "rtol")) / 100);
  }
  EXPECT_EQ(seen, (std::vector<long>{1, 3}));
  const nlohmann::json s = nlohmann::json::parse(ReadFile(mc / "error_estimate.json"));
  EXPECT_EQ(s["samples"].get<int>(), 2);

  // Out of range, and where no summaries are written.
  const auto refused = [&](std::vector<std::string> args, const std::string& message) {
    args.insert(args.begin(), {"montecarlo", study.string(), "--out", (dir / "x").string()});
    const Outcome o = Recap(args, dir);
    EXPECT_EQ(o.status, 2) << o.err;
    EXPECT_THAT(o.err, HasSubstr(message));
  };
  refused({"--error-estimate", "5"}, "--error-estimate 5: allowed 1 <= N <= 4");
  refused({"--error-estimate", "-1"}, "--error-estimate -1: allowed N >= 1");
  refused({"--error-estimate", "1", "--shard", "1/2"}, "not with --shard, --samples or MPI");
  EXPECT_FALSE(fs::exists(dir / "x"));

  // After merging shards.
  const fs::path sharded = dir / "sharded";
  for (const char* shard : {"1/2", "2/2"}) {
    ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", sharded.string(), "--shard", shard,
                     "--quiet"},
                    dir)
                  .status,
              0);
  }
  const Outcome merge = Recap({"montecarlo", study.string(), "--out", sharded.string(), "--merge",
                               "--error-estimate", "2", "--quiet"},
                              dir);
  ASSERT_EQ(merge.status, 0) << merge.err;
  EXPECT_EQ(ReadFile(sharded / "error_estimate.csv"), ReadFile(mc / "error_estimate.csv"));
}

TEST(MonteCarlo, RejectsABadStudyFileWithStatus2AndTheLine) {
  const fs::path dir = TestDir();
  const fs::path study = dir / "bad.study.toml";
  WriteFile(study,
            "[study]\nscenario = \"" + kScenario +
                "\"\nsamples = 3\nseed = 1\n\n"
                "[distributions]\n\"target.mass\" = { dist = \"normal\", mean = 50, sd = -2 }\n");
  const Outcome bad = Recap({"montecarlo", study.string(), "--out", (dir / "out").string()}, dir);
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("bad.study.toml:7:"));
  EXPECT_THAT(bad.err, HasSubstr("sd = -2 must be >= 0"));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(MonteCarlo, ShardsRunApartAndMergedEqualOneRunOfTheWholeStudy) {
  const fs::path dir = TestDir();
  const int samples = 7;
  const fs::path study = WriteStudy(dir, samples);
  const Outcome whole = Recap({"montecarlo", study.string(), "--out", (dir / "whole").string(),
                               "--threads", "1"}, dir);
  ASSERT_EQ(whole.status, 0) << whole.err;

  // The three shards at the same time, as a job array starts them, into one folder.
  const fs::path out = dir / "sharded";
  std::vector<pid_t> shards;
  for (const std::string k : {"1", "2", "3"}) {
    fs::create_directories(dir / k);
    shards.push_back(Spawn({RECAP_EXECUTABLE, "montecarlo", study.string(), "--out",
                            out.string(), "--shard", k + "/3", "--threads", "1"},
                           dir / k));
  }
  for (const pid_t pid : shards) ASSERT_EQ(Wait(pid), 0);
  // 7 samples in 3 contiguous blocks: [0, 2), [2, 4), [4, 7).
  EXPECT_EQ(RowsOf(out / "runs.samples-0-2.csv").size(), 2u);
  EXPECT_EQ(RowsOf(out / "runs.samples-2-4.csv").size(), 2u);
  EXPECT_EQ(RowsOf(out / "runs.samples-4-7.csv").size(), 3u);
  EXPECT_THAT(ReadFile(dir / "2" / "stdout.txt"), HasSubstr("samples 2 to 3: 2 samples run"));
  EXPECT_FALSE(fs::exists(out / "summary.json")) << "a shard writes no study summary";

  const Outcome merged = Recap({"montecarlo", study.string(), "--out", out.string(), "--merge"},
                               dir);
  ASSERT_EQ(merged.status, 0) << merged.err;
  EXPECT_THAT(merged.out, HasSubstr("merged 3 files"));
  EXPECT_THAT(merged.out, HasSubstr("7 of 7 samples"));
  EXPECT_EQ(WithoutLastColumn(ReadFile(out / "runs.csv")),
            WithoutLastColumn(SortedRunsCsv(dir / "whole")));
  EXPECT_EQ(ReadFile(out / "summary.json"), ReadFile(dir / "whole" / "summary.json"));
  EXPECT_EQ(ReadFile(out / "summary.md"), ReadFile(dir / "whole" / "summary.md"));
  // Merging again (the shards' rows are now also in runs.csv) changes nothing.
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", out.string(), "--merge"}, dir).status,
            0);
  EXPECT_EQ(ReadFile(out / "summary.json"), ReadFile(dir / "whole" / "summary.json"));
  EXPECT_EQ(Rows(out), Rows(dir / "whole"));
}

TEST(MonteCarlo, AShardResumesFromItsOwnRowsFileAndAMergeNamesWhatIsMissing) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 6);
  const fs::path out = dir / "out";
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", out.string(), "--samples", "0:3"}, dir)
                .status,
            0);
  const fs::path rows = out / "runs.samples-0-3.csv";
  const std::string complete = ReadFile(rows);
  WriteFile(dir / "complete.csv", complete);
  // A shard killed after its first row, in the middle of the second.
  const size_t first_row_end = complete.find('\n', complete.find('\n') + 1) + 1;
  WriteFile(rows, complete.substr(0, first_row_end) + "1,123,4.5");
  const Outcome resumed =
      Recap({"montecarlo", study.string(), "--out", out.string(), "--shard", "1/2"}, dir);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  EXPECT_THAT(resumed.out, HasSubstr("2 samples run"));
  EXPECT_THAT(resumed.out, HasSubstr("1 resumed from the folder"));
  // Every sample once, with the numbers of the uninterrupted shard.
  EXPECT_EQ(RowsOf(rows), RowsOf(dir / "complete.csv"));
  EXPECT_EQ(RowsOf(rows).size(), 3u);

  const Outcome partial = Recap({"montecarlo", study.string(), "--out", out.string(), "--merge"},
                                dir);
  ASSERT_EQ(partial.status, 0) << partial.err;
  EXPECT_THAT(partial.out, HasSubstr("3 of 6 samples"));
  EXPECT_THAT(partial.err, HasSubstr("3 samples are in no shard yet: 3-5"));
  const nlohmann::json summary = nlohmann::json::parse(ReadFile(out / "summary.json"));
  EXPECT_EQ(summary["finished"].get<int>(), 3);
}

TEST(MonteCarlo, MergeRefusesShardsOfAnotherStudy) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 4, 11);
  const fs::path other = WriteStudy(dir, 4, 12, "other.study.toml");
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", (dir / "a").string(), "--shard", "1/2"},
                  dir).status,
            0);
  ASSERT_EQ(Recap({"montecarlo", other.string(), "--out", (dir / "b").string(), "--shard", "2/2"},
                  dir).status,
            0);
  // A folder of another study given with --from.
  const Outcome from = Recap({"montecarlo", study.string(), "--out", (dir / "a").string(),
                              "--merge", "--from", (dir / "b").string()}, dir);
  EXPECT_EQ(from.status, 2);
  EXPECT_THAT(from.err, HasSubstr("was started by a different study"));
  EXPECT_THAT(from.err, HasSubstr("folder: study.seed = 12"));
  // A shard file of another study copied into the folder: its seeds give it away.
  fs::copy_file(dir / "b" / "runs.samples-2-4.csv", dir / "a" / "runs.samples-2-4.csv");
  const Outcome copied =
      Recap({"montecarlo", study.string(), "--out", (dir / "a").string(), "--merge"}, dir);
  EXPECT_EQ(copied.status, 2);
  EXPECT_THAT(copied.err, HasSubstr("runs.samples-2-4.csv:2: sample "));
  EXPECT_THAT(copied.err, HasSubstr("(its seed or drawn values differ): a shard of another study"));
  EXPECT_FALSE(fs::exists(dir / "a" / "runs.csv")) << "a refused merge writes nothing";
}

TEST(MonteCarlo, ShardSlurmCountsArrayTasksFromTheArraysFirstId) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 6);
  ScopedEnvironment env;
  // sbatch --array=4-6: the second task (id 5) is shard 2/3, samples 2 and 3.
  env.Set("SLURM_ARRAY_TASK_ID", "5");
  env.Set("SLURM_ARRAY_TASK_MIN", "4");
  env.Set("SLURM_ARRAY_TASK_COUNT", "3");
  env.Unset("SLURM_ARRAY_TASK_STEP");
  const Outcome task = Recap({"montecarlo", study.string(), "--out", (dir / "out").string(),
                              "--shard", "slurm"}, dir);
  ASSERT_EQ(task.status, 0) << task.err;
  EXPECT_EQ(RowsOf(dir / "out" / "runs.samples-2-4.csv").size(), 2u);
  // --array=0-10:5 (ids 0, 5, 10): id 10 is shard 3/3.
  env.Set("SLURM_ARRAY_TASK_ID", "10");
  env.Set("SLURM_ARRAY_TASK_MIN", "0");
  env.Set("SLURM_ARRAY_TASK_STEP", "5");
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", (dir / "out").string(), "--shard",
                   "slurm"}, dir).status,
            0);
  EXPECT_EQ(RowsOf(dir / "out" / "runs.samples-4-6.csv").size(), 2u);
  // Outside a job array: a usage error that says what to do.
  env.Unset("SLURM_ARRAY_TASK_ID");
  const Outcome outside = Recap({"montecarlo", study.string(), "--out", (dir / "out").string(),
                                 "--shard", "slurm"}, dir);
  EXPECT_EQ(outside.status, 2);
  EXPECT_THAT(outside.err, HasSubstr("sbatch --array"));
  const Outcome bad = Recap({"montecarlo", study.string(), "--out", (dir / "out").string(),
                             "--shard", "4/3"}, dir);
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("1 <= K <= N"));
}

// The first CPU this process may run on, for taskset.
int FirstAllowedCpu() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return 0;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) return cpu;
  }
  return 0;
}

TEST(MonteCarlo, DefaultThreadsFollowTheCpuAffinityAndTheBatchEnvironment) {
  const fs::path dir = TestDir();
  const fs::path study = WriteStudy(dir, 2);
  ScopedEnvironment env;
  env.Unset("OMP_NUM_THREADS");
  env.Unset("SLURM_CPUS_PER_TASK");
  // taskset (util-linux) pins recap to one CPU: one worker thread.
  const Outcome pinned =
      RunProgram({"/usr/bin/taskset", "-c", std::to_string(FirstAllowedCpu()), RECAP_EXECUTABLE,
                  "montecarlo", study.string(), "--out", (dir / "pinned").string()},
                 dir);
  ASSERT_EQ(pinned.status, 0) << pinned.err;
  EXPECT_THAT(pinned.out, HasSubstr("on 1 thread (the CPUs it may run on)"));

  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  const int cpus = CPU_COUNT(&set);
  const Outcome free = Recap({"montecarlo", study.string(), "--out", (dir / "free").string()}, dir);
  ASSERT_EQ(free.status, 0) << free.err;
  EXPECT_THAT(free.out, HasSubstr("on " + std::to_string(cpus) + " thread"));
  if (cpus >= 2) {
    env.Set("SLURM_CPUS_PER_TASK", "1");
    const Outcome slurm =
        Recap({"montecarlo", study.string(), "--out", (dir / "slurm").string()}, dir);
    EXPECT_THAT(slurm.out, HasSubstr("on 1 thread (SLURM_CPUS_PER_TASK=1)"));
    env.Unset("SLURM_CPUS_PER_TASK");
    env.Set("OMP_NUM_THREADS", "1,1");
    const Outcome omp = Recap({"montecarlo", study.string(), "--out", (dir / "omp").string()}, dir);
    EXPECT_THAT(omp.out, HasSubstr("on 1 thread (OMP_NUM_THREADS=1)"));
    // --threads wins over all of them.
    const Outcome given = Recap({"montecarlo", study.string(), "--out", (dir / "given").string(),
                                 "--threads", "2"}, dir);
    EXPECT_THAT(given.out, HasSubstr("on 2 threads (--threads)"));
  }
}

TEST(MonteCarlo, ProgressLinesInALogCountTheResumedSamples) {
  const fs::path dir = TestDir();
  const int samples = 4;
  const fs::path study = WriteStudy(dir, samples);
  const fs::path out = dir / "out";
  ASSERT_EQ(Recap({"montecarlo", study.string(), "--out", out.string()}, dir).status, 0);
  // Keep the header and two rows: a study interrupted after two samples.
  std::istringstream in(ReadFile(out / "runs.csv"));
  std::string kept, line;
  for (int i = 0; i < 3 && std::getline(in, line); ++i) kept += line + "\n";
  WriteFile(out / "runs.csv", kept);
  const Outcome resumed = Recap({"montecarlo", study.string(), "--out", out.string(),
                                 "--threads", "1", "--progress-interval", "0.000001"},
                                dir);
  ASSERT_EQ(resumed.status, 0) << resumed.err;
  // stderr is a file here: plain lines, one per finished sample at this interval, with the
  // totals of the whole study.
  EXPECT_THAT(resumed.err, HasSubstr("recap montecarlo: 3/4 samples (75.0%, 2 resumed), "));
  EXPECT_THAT(resumed.err, HasSubstr("recap montecarlo: 4/4 samples (100.0%, 2 resumed), "));
  EXPECT_THAT(resumed.err, HasSubstr("ETA"));
  EXPECT_EQ(resumed.err.find('\r'), std::string::npos);
  const Outcome bad = Recap({"montecarlo", study.string(), "--out", out.string(),
                             "--progress-interval", "0"}, dir);
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("--progress-interval 0: allowed > 0"));
}

}  // namespace
