// The `recap` executable as a user meets it: help, version, and usage errors with exit status 2
// (cli/commands.h). Each test runs the real binary and captures its stdout and stderr.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

extern char** environ;

namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::StartsWith;

struct Outcome {
  int status = -1;  // exit status, or 128 + signal number
  std::string out;
  std::string err;
};

// An unlinked temporary file that collects one stream of the child.
class CaptureFile {
 public:
  CaptureFile() {
    std::string path = ::testing::TempDir() + "recap_cli_test_XXXXXX";
    fd_ = mkstemp(path.data());
    if (fd_ < 0) throw std::runtime_error("mkstemp: " + std::string(std::strerror(errno)));
    unlink(path.c_str());
  }
  CaptureFile(const CaptureFile&) = delete;
  CaptureFile& operator=(const CaptureFile&) = delete;
  ~CaptureFile() { close(fd_); }

  int fd() const { return fd_; }
  std::string Contents() const {
    std::string text;
    char buffer[4096];
    lseek(fd_, 0, SEEK_SET);
    for (ssize_t n; (n = read(fd_, buffer, sizeof buffer)) > 0;) text.append(buffer, n);
    return text;
  }

 private:
  int fd_ = -1;
};

// `extra_env`: "NAME=value" entries that replace the test's own of the same names.
Outcome RunRecap(const std::vector<std::string>& args,
                 const std::vector<std::string>& extra_env = {}) {
  CaptureFile out, err;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out.fd(), STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err.fd(), STDERR_FILENO);

  std::vector<std::string> argv_storage = {RECAP_EXECUTABLE};
  argv_storage.insert(argv_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& arg : argv_storage) argv.push_back(arg.data());
  argv.push_back(nullptr);

  std::vector<std::string> env_storage = extra_env;
  std::vector<char*> env;
  for (std::string& entry : env_storage) env.push_back(entry.data());
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string_view inherited(*entry);
    const auto overridden = [&](const std::string& mine) {
      return inherited.substr(0, inherited.find('=') + 1) == mine.substr(0, mine.find('=') + 1);
    };
    if (std::none_of(extra_env.begin(), extra_env.end(), overridden)) env.push_back(*entry);
  }
  env.push_back(nullptr);

  pid_t pid = 0;
  const int spawn_error =
      posix_spawn(&pid, RECAP_EXECUTABLE, &actions, nullptr, argv.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  if (spawn_error != 0) {
    throw std::runtime_error("posix_spawn " RECAP_EXECUTABLE ": " +
                             std::string(std::strerror(spawn_error)));
  }
  int wait_status = 0;
  while (waitpid(pid, &wait_status, 0) < 0 && errno == EINTR) {
  }
  Outcome run;
  run.status = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
  run.out = out.Contents();
  run.err = err.Contents();
  return run;
}

// The subcommand names listed under "Subcommands:" in `recap --help`.
std::vector<std::string> CommandsListedInHelp(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream lines(help);
  bool in_list = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("Subcommands:", 0) == 0) {
      in_list = true;
    } else if (in_list && line.rfind("  ", 0) == 0) {
      std::istringstream words(line);
      std::string name;
      words >> name;
      names.push_back(name);
    } else if (in_list) {
      break;
    }
  }
  return names;
}

TEST(Cli, HelpExitsZeroAndShowsUsage) {
  const Outcome run = RunRecap({"--help"});
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("Usage: "));
  EXPECT_THAT(run.out, HasSubstr("--version"));
  EXPECT_THAT(run.out, HasSubstr("Exit status:"));
  EXPECT_THAT(run.err, IsEmpty());
}

TEST(Cli, VersionFlagPrintsTheCMakeProjectVersion) {
  const Outcome run = RunRecap({"--version"});
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(run.out, "recap " RECAP_EXPECTED_VERSION "\n");
  EXPECT_THAT(run.err, IsEmpty());
}

TEST(Cli, VersionCommandAgreesWithVersionFlag) {
  const Outcome plain = RunRecap({"version"});
  EXPECT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(plain.out, "recap " RECAP_EXPECTED_VERSION "\n");

  const Outcome build = RunRecap({"version", "--build"});
  EXPECT_EQ(build.status, 0) << build.err;
  EXPECT_THAT(build.out, StartsWith("recap " RECAP_EXPECTED_VERSION "\n"));
  EXPECT_THAT(build.out, HasSubstr("build type: "));
  EXPECT_THAT(build.out, HasSubstr("compiler: "));
  EXPECT_THAT(build.out, HasSubstr("\nSUNDIALS 6.4.1 (/"));
  // CMake's RECAP_PGO, as configured for this build (scripts/build-pgo)
  const std::string pgo = RECAP_EXPECTED_PGO;
  const std::string pgo_line =
      pgo == "OFF"   ? "off\n"
      : pgo == "USE" ? "optimised with a profile"
                     : "instrumented";
  EXPECT_THAT(build.out, HasSubstr("\nprofile-guided optimisation: " + pgo_line));
}

TEST(Cli, EveryListedCommandHasHelp) {
  const std::vector<std::string> commands = CommandsListedInHelp(RunRecap({"--help"}).out);
  ASSERT_THAT(commands, ::testing::Contains("version"));
  for (const std::string& command : commands) {
    const Outcome run = RunRecap({command, "--help"});
    EXPECT_EQ(run.status, 0) << command << ": " << run.err;
    EXPECT_THAT(run.out, HasSubstr("Usage: ")) << command;
    EXPECT_THAT(run.out, HasSubstr(command)) << command;
  }
}

TEST(Cli, UnknownCommandIsAUsageError) {
  const Outcome run = RunRecap({"frobnicate"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, StartsWith("recap: error: unknown command 'frobnicate'"));
  EXPECT_THAT(run.err, HasSubstr("version"));  // names the commands that exist
  EXPECT_THAT(run.err, HasSubstr("--help"));
  EXPECT_THAT(run.out, IsEmpty());
}

TEST(Cli, UnknownOptionIsAUsageError) {
  const Outcome run = RunRecap({"--frobnicate"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, StartsWith("recap: error: unknown option '--frobnicate'"));
  EXPECT_THAT(run.out, IsEmpty());
}

TEST(Cli, UnknownOptionOfACommandIsAUsageError) {
  const Outcome run = RunRecap({"version", "--frobnicate"});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, StartsWith("recap: error: unknown option '--frobnicate'"));
  EXPECT_THAT(run.err, HasSubstr("recap version --help"));
  EXPECT_THAT(run.out, IsEmpty());
}

TEST(Cli, MissingCommandIsAUsageError) {
  const Outcome run = RunRecap({});
  EXPECT_EQ(run.status, 2);
  EXPECT_THAT(run.err, StartsWith("recap: error: a command is required"));
  EXPECT_THAT(run.out, IsEmpty());
}

// `recap estimate` as a user meets its failures (docs/estimation.md): a fit that cannot
// converge exits 3 and says so in its files, apart from "not identifiable"; a malformed log
// exits 2 naming the file, line and column, and writes nothing.
TEST(Cli, EstimateThatDoesNotConvergeExitsThreeAndWritesTheOutcome) {
  const std::string dir = ::testing::TempDir() + "recap_cli_estimate_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  const Outcome sim = RunRecap({"simulate", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml",
                                "--observe", "100", "--noise-position", "0.001", "--out",
                                dir + "/log", "--quiet"});
  ASSERT_EQ(sim.status, 0) << sim.err;
  const Outcome run = RunRecap({"estimate", dir + "/log/observations.csv", "--out", dir + "/est",
                                "--max-iterations", "1", "--starts", "1", "--no-profile"});
  EXPECT_EQ(run.status, 3) << run.err;
  EXPECT_THAT(run.out, HasSubstr("NOT converged"));
  EXPECT_THAT(run.out, HasSubstr("did not converge"));
  std::ifstream json(dir + "/est/estimate.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_THAT(text, HasSubstr("\"outcome\": \"not_converged\""));

  // The same log with a corrupted cell: exit 2, the line and the column's name, no folder.
  std::ifstream in(dir + "/log/observations.csv");
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  const size_t comma = second.find(',', second.find(',') + 1);  // before target_y_m
  second = second.substr(0, comma + 1) + "abc" + second.substr(second.find(',', comma + 1));
  std::ofstream(dir + "/bad.csv") << header << "\n" << first << "\n" << second << "\n";
  const Outcome bad = RunRecap({"estimate", dir + "/bad.csv", "--out", dir + "/bad"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("bad.csv:3: column target_y_m: 'abc' is not a finite number"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad"));
  std::filesystem::remove_all(dir);
}

std::string LineStartingWith(const std::string& text, const std::string& prefix) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(prefix, 0) == 0) return line;
  }
  return "";
}

std::string FileContents(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// scripts/build-sundials compiles Debian's SUNDIALS source with the optimisation Debian's own
// build drops. Same source, same arithmetic: paper-simulation's whole time series and event
// list must be the same bytes when the process loads Debian's libsundials instead (the
// RUNPATH gives way to LD_LIBRARY_PATH). Skipped when this build links Debian's library.
TEST(OptimisedSundials, GivesTheSameNumbersAsDebiansLibrary) {
  const std::string system_dir = RECAP_SYSTEM_LIBDIR;
  const std::vector<std::string> debian = {"LD_LIBRARY_PATH=" + system_dir};
  const std::string ours = LineStartingWith(RunRecap({"version", "--build"}).out, "SUNDIALS ");
  ASSERT_THAT(ours, StartsWith("SUNDIALS 6.4.1 ("));
  if (ours.find(system_dir + "/") != std::string::npos) {
    GTEST_SKIP() << "this build links Debian's libsundials: " << ours;
  }
  if (!std::filesystem::exists(system_dir + "/libsundials_cvodes.so.6")) {
    GTEST_SKIP() << "no Debian libsundials in " << system_dir;
  }
  const std::string theirs =
      LineStartingWith(RunRecap({"version", "--build"}, debian).out, "SUNDIALS ");
  ASSERT_THAT(theirs, HasSubstr("(" + system_dir + "/libsundials_cvodes.so.6)"));
  EXPECT_THAT(ours, HasSubstr("Debian's source built with optimisation"));
  EXPECT_THAT(theirs, HasSubstr("Debian's binary, compiled without optimisation"));

  const std::filesystem::path dir =
      ::testing::TempDir() + "recap_cli_sundials_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  const std::string scenario = RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml";
  const Outcome a = RunRecap({"simulate", scenario, "--out", (dir / "ours").string(), "--quiet"});
  const Outcome b = RunRecap(
      {"simulate", scenario, "--out", (dir / "debian").string(), "--quiet"}, debian);
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  for (const char* file : {"timeseries.csv", "events.csv"}) {
    const std::string mine = FileContents(dir / "ours" / file);
    EXPECT_GT(mine.size(), 1000u) << file;
    EXPECT_TRUE(mine == FileContents(dir / "debian" / file)) << file << " differs";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
