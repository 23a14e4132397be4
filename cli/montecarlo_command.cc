// `recap montecarlo STUDY [--out DIR] [--threads N] [--force] [--mpi] [--quiet]`
// (docs/montecarlo.md).
#include <fmt/core.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "commands.h"
#include "recap/planner/scenario_io.h"
#include "recap/studies/mpi_runner.h"
#include "recap/studies/runner.h"
#include "recap/studies/study.h"
#include "recap/studies/summary.h"

namespace recap::cli {
namespace {

struct MonteCarloOptions {
  std::string study;
  std::string out;
  int threads = 0;
  bool force = false;
  bool mpi = false;
  bool quiet = false;
};

// Set by SIGINT/SIGTERM: the runner stops handing out samples, drops the ones in flight and
// the command writes the summaries of what finished (a later run resumes).
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);
void OnInterrupt(int) { g_interrupted.store(true); }

class InterruptGuard {
 public:
  InterruptGuard() {
    previous_int_ = std::signal(SIGINT, OnInterrupt);
    previous_term_ = std::signal(SIGTERM, OnInterrupt);
  }
  ~InterruptGuard() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

std::string Duration(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, (s / 60) % 60);
  if (s >= 60) return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}s", s);
}

// "  412/1000 samples  7.9 runs/s  ETA 1m14s", redrawn at most 4 times a second, only on a
// terminal (a log file or a CI console gets no carriage-return noise).
class ProgressLine {
 public:
  explicit ProgressLine(bool enabled) : enabled_(enabled && isatty(STDERR_FILENO)) {}
  void Update(int64_t done, int64_t total) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
    const std::string eta =
        rate > 0 ? Duration(static_cast<double>(total - done) / rate) : std::string("-");
    fmt::print(stderr, "\r{:>6}/{} samples  {:.1f} runs/s  ETA {}   ", done, total, rate, eta);
    shown_ = true;
  }
  void Finish() {
    if (shown_) fmt::print(stderr, "\n");
    shown_ = false;
  }

 private:
  bool enabled_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_{};
};

void PrintResult(const studies::Study& study, const studies::StudyFolder& folder,
                 const studies::RunStats& stats, const nlohmann::json& s) {
  const auto& success = s["success"];
  fmt::print("{}: {} samples run in {:.1f} s ({:.2f} runs/s){}\n", study.source_name(),
             stats.ran, stats.wall_time,
             stats.wall_time > 0 ? static_cast<double>(stats.ran) / stats.wall_time : 0.0,
             folder.resumed() > 0 ? fmt::format(", {} resumed from the folder", folder.resumed())
                                  : std::string());
  fmt::print("captured {} of {}: {:.1f}% (Wilson 95% {:.1f}% to {:.1f}%)\n",
             success["captured"].get<int64_t>(), success["runs"].get<int64_t>(),
             success["rate"].is_null() ? 0.0 : 100 * success["rate"].get<double>(),
             100 * success["wilson_95"][0].get<double>(),
             100 * success["wilson_95"][1].get<double>());
  const auto& t = s["capture_time_s"];
  if (!t["median"].is_null()) {
    fmt::print("t_c mean {:.3f} s, median {:.3f} s, p90 {:.3f} s, p99 {:.3f} s\n",
               t["mean"].get<double>(), t["median"].get<double>(), t["p90"].get<double>(),
               t["p99"].get<double>());
  }
  std::string failures;
  for (const char* outcome : {"ESCAPED", "TIMEOUT", "FAULT", studies::kInvalidOutcome}) {
    failures += fmt::format("{}{} {}", failures.empty() ? "" : ", ", outcome,
                            s["outcomes"][outcome].get<int64_t>());
  }
  fmt::print("failures: {}\nresults in {}/\n", failures, folder.path().string());
}

void RunMonteCarlo(const MonteCarloOptions& opts) {
  if (opts.threads < 0) throw UsageError("--threads must be >= 0 (0: every core)");
  const bool use_mpi = opts.mpi || studies::LaunchedByMpi();
  if (use_mpi && !studies::MpiBuilt()) {
    throw UsageError("--mpi: this recap was built without MPI (configure with RECAP_WITH_MPI=ON "
                     "and libopenmpi-dev installed)");
  }
  std::optional<studies::MpiSession> mpi;
  if (use_mpi) mpi.emplace();
  const bool root = !mpi || mpi->rank() == 0;

  studies::Study study;
  try {
    study = studies::Study::FromFile(opts.study);
  } catch (const planner::InputError& e) {
    // Every rank reads the same file and fails alike: one message is enough.
    if (!root) throw CLI::RuntimeError(kExitUsageError);
    throw UsageError(e.what());
  }
  studies::RunOptions run;
  run.threads = opts.threads;
  run.cancel = &g_interrupted;
  if (mpi && !root) {
    studies::RunStudyMpi(study, nullptr, run, *mpi);
    return;
  }

  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path("results") /
                             std::filesystem::path(opts.study).filename().replace_extension("")
                                 .replace_extension("")
                       : std::filesystem::path(opts.out);
  std::unique_ptr<studies::StudyFolder> folder;
  try {
    folder = std::make_unique<studies::StudyFolder>(study, out, opts.force);
  } catch (...) {
    if (mpi) studies::StopMpiWorkers(*mpi);
    throw;
  }
  ProgressLine progress(!opts.quiet);
  run.progress = [&progress](int64_t done, int64_t total) { progress.Update(done, total); };
  g_interrupted.store(false);
  studies::RunStats stats;
  {
    InterruptGuard guard;
    stats = mpi ? studies::RunStudyMpi(study, folder.get(), run, *mpi)
                : studies::RunStudy(study, *folder, run);
  }
  progress.Finish();
  studies::WriteSummaries(study, *folder);
  const nlohmann::json summary = studies::StudySummary(study, folder->Rows());
  if (!opts.quiet) PrintResult(study, *folder, stats, summary);
  if (stats.cancelled) {
    fmt::print(stderr,
               "recap: interrupted: {} of {} samples finished; run the same command again to "
               "resume\n",
               summary["finished"].get<int64_t>(), study.samples());
    throw CLI::RuntimeError(130);
  }
}

}  // namespace

void RegisterMonteCarlo(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "montecarlo", "Run a Monte-Carlo robustness study: runs.csv, summary.json, summary.md");
  auto opts = std::make_shared<MonteCarloOptions>();
  cmd->add_option("STUDY", opts->study, "Study file (TOML, docs/montecarlo.md)")->required();
  cmd->add_option("--out", opts->out,
                  "Result folder (default: results/<study name>); an existing one resumes");
  cmd->add_option("--threads", opts->threads, "Worker threads (default 0: every core)");
  cmd->add_flag("--force", opts->force, "Discard the result folder's rows and start afresh");
  cmd->add_flag("--mpi", opts->mpi,
                "Cluster mode under mpirun (also chosen when mpirun started recap)");
  cmd->add_flag("--quiet", opts->quiet, "No progress line and no result lines");
  cmd->footer(
      "Each finished sample is appended to runs.csv at once: an interrupted study resumes\n"
      "when run again into the same folder. A study file changed since is refused.\n"
      "Replay one sample with: recap simulate --study STUDY --sample K");
  cmd->callback([opts] { RunMonteCarlo(*opts); });
}

RECAP_COMMAND(40, RegisterMonteCarlo);

}  // namespace recap::cli
