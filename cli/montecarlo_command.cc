// `recap montecarlo STUDY [--out DIR] [--threads N] [--force] [--mpi] [--quiet]
//  [--shard K/N | --shard slurm | --samples A:B] [--merge [--from DIR]...] [--wait-lock]
//  [--progress-interval S] [--error-estimate N]` (docs/montecarlo.md).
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
#include <charconv>
#include <cstdlib>
#include <utility>
#include <vector>

#include "batch.h"
#include "commands.h"
#include "options.h"
#include "recap/common/output.h"
#include "recap/planner/scenario_io.h"
#include "recap/studies/error_estimate.h"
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
  std::string shard;    // "K/N" or "slurm"
  std::string samples;  // "A:B"
  bool merge = false;
  std::vector<std::string> from;
  bool wait_lock = false;
  double progress_interval = 10.0;
  int64_t error_estimate = 0;  // samples rerun at a hundredth of the tolerances; 0: none
};

int64_t ParseInteger(const std::string& text, const std::string& option) {
  int64_t value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size()) {
    throw UsageError(fmt::format("{}: '{}' is not an integer", option, text));
  }
  return value;
}

// A Slurm job array's task as shard K of N. Slurm numbers tasks as --array says (0-9, 1-10,
// 0-18:2, ...); K counts them from 1: K = (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) /
// SLURM_ARRAY_TASK_STEP + 1, N = SLURM_ARRAY_TASK_COUNT.
std::pair<int64_t, int64_t> SlurmShard() {
  const auto get = [](const char* name) -> std::optional<int64_t> {
    const char* text = std::getenv(name);
    if (text == nullptr || *text == '\0') return std::nullopt;
    return ParseInteger(text, std::string("--shard slurm: ") + name);
  };
  const auto id = get("SLURM_ARRAY_TASK_ID"), count = get("SLURM_ARRAY_TASK_COUNT"),
             min = get("SLURM_ARRAY_TASK_MIN");
  if (!id || !count || !min) {
    throw UsageError(
        "--shard slurm: SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_MIN "
        "are not all set: run it as a task of a job array (sbatch --array=1-N), or give "
        "--shard K/N");
  }
  const int64_t step = get("SLURM_ARRAY_TASK_STEP").value_or(1);
  if (step < 1 || (*id - *min) % step != 0 || *id < *min ||
      (*id - *min) / step + 1 > *count) {
    throw UsageError(fmt::format(
        "--shard slurm: task {} of an array of {} tasks from {} in steps of {} is not a regular "
        "range (--array=A-B or A-B:S): give --shard K/N yourself",
        *id, *count, *min, step));
  }
  return {(*id - *min) / step + 1, *count};
}

// --shard or --samples as a range of the study's samples; nullopt for the whole study.
std::optional<studies::SampleRange> ChooseSamples(const MonteCarloOptions& opts,
                                                  const studies::Study& study) {
  if (!opts.shard.empty()) {
    std::pair<int64_t, int64_t> kn;
    if (opts.shard == "slurm") {
      kn = SlurmShard();
    } else {
      const size_t slash = opts.shard.find('/');
      if (slash == std::string::npos) {
        throw UsageError(fmt::format(
            "--shard {}: expected K/N (shard K of N, 1 <= K <= N) or slurm", opts.shard));
      }
      kn = {ParseInteger(opts.shard.substr(0, slash), "--shard " + opts.shard),
            ParseInteger(opts.shard.substr(slash + 1), "--shard " + opts.shard)};
    }
    try {
      return studies::ShardRange(study.samples(), kn.first, kn.second);
    } catch (const std::invalid_argument& e) {
      throw UsageError(fmt::format("--shard {}: {}", opts.shard, e.what()));
    }
  }
  if (!opts.samples.empty()) {
    const size_t colon = opts.samples.find(':');
    if (colon == std::string::npos) {
      throw UsageError(fmt::format(
          "--samples {}: expected A:B (samples A to B - 1, 0 <= A < B <= {})", opts.samples,
          study.samples()));
    }
    const studies::SampleRange range{
        ParseInteger(opts.samples.substr(0, colon), "--samples " + opts.samples),
        ParseInteger(opts.samples.substr(colon + 1), "--samples " + opts.samples)};
    if (range.begin < 0 || range.begin >= range.end || range.end > study.samples()) {
      throw UsageError(fmt::format(
          "--samples {}: allowed A:B with 0 <= A < B <= {} (the study's samples; B is not "
          "included)",
          opts.samples, study.samples()));
    }
    return range;
  }
  return std::nullopt;
}

void PrintResult(const studies::Study& study, const studies::StudyFolder& folder,
                 const studies::RunStats& stats, const nlohmann::json& s,
                 const std::string& workers) {
  const auto& success = s["success"];
  const auto& shard = folder.shard();
  fmt::print("{}{}: {} samples run in {:.1f} s ({:.2f} runs/s) on {}{}\n", study.source_name(),
             shard ? fmt::format(" samples {} to {}", shard->begin, shard->end - 1) : "",
             stats.ran, stats.wall_time,
             stats.wall_time > 0 ? static_cast<double>(stats.ran) / stats.wall_time : 0.0,
             workers,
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
  if (shard) {
    fmt::print("failures: {}\nrows in {}; when every shard is done, combine them with\n"
               "  recap montecarlo {} --out {} --merge\n",
               failures, folder.rows_path().string(), study.source_name(),
               folder.path().string());
  } else {
    fmt::print("failures: {}\nresults in {}/\n", failures, folder.path().string());
  }
}

std::string Ranges(const std::vector<studies::SampleRange>& ranges) {
  std::string text;
  for (const studies::SampleRange& r : ranges) {
    if (!text.empty()) text += ", ";
    text += r.size() == 1 ? fmt::format("{}", r.begin)
                          : fmt::format("{}-{}", r.begin, r.end - 1);
  }
  return text;
}

void RunMerge(const MonteCarloOptions& opts, const studies::Study& study,
              const std::filesystem::path& out) {
  std::vector<std::filesystem::path> more(opts.from.begin(), opts.from.end());
  const studies::MergeResult r = studies::MergeShards(study, out, more);
  if (!opts.quiet) {
    fmt::print("{}: merged {} files into {}/runs.csv: {} of {} samples\n", study.source_name(),
               r.files.size(), out.string(), r.rows, study.samples());
    for (const auto& file : r.files) fmt::print("  {}\n", file.string());
  }
  if (!r.missing.empty()) {
    fmt::print(stderr,
               "recap: warning: {} samples are in no shard yet: {}; run the missing shards (or "
               "recap montecarlo {} --out {} to run them here) and merge again\n",
               study.samples() - r.rows, Ranges(r.missing), study.source_name(), out.string());
  }
}

// --error-estimate N: N samples spread over the study, each run again at a hundredth of its
// tolerances (error_estimate.h), into error_estimate.csv and error_estimate.json.
void RunErrorEstimate(const MonteCarloOptions& opts, const studies::Study& study,
                      const std::filesystem::path& out, studies::RunOptions run) {
  const std::vector<int64_t> samples =
      studies::ErrorEstimateSamples(study.samples(), opts.error_estimate);
  Progress progress("error estimate", "samples", !opts.quiet, opts.progress_interval);
  progress.Start(static_cast<int64_t>(samples.size()), 0);
  run.progress = [&progress](int64_t done, int64_t) { progress.Update(done); };
  g_interrupted.store(false);
  std::vector<studies::SampleErrorEstimate> estimates;
  {
    InterruptGuard guard(/*also_sigterm=*/true);
    estimates = studies::EstimateStudyError(study, samples, run);
  }
  progress.Finish();
  if (g_interrupted.load()) {
    // Nothing half-written: the files are written whole, and only for a finished estimate.
    fmt::print(stderr, "recap: interrupted: the error estimate was not written\n");
    throw CLI::RuntimeError(130);
  }
  studies::WriteErrorEstimate(study, estimates, out);
  if (opts.quiet) return;
  const nlohmann::json s = studies::ErrorEstimateSummary(study, estimates);
  const auto& tc = s["capture_time_error_s"];
  const auto seconds = [](const nlohmann::json& v) {
    return v.is_null() ? std::string("-") : fmt::format("{:.1e} s", v.get<double>());
  };
  fmt::print("integration error: {} samples run again at a hundredth of their tolerances\n"
             "  |t_c - t_c,ref| median {}, p90 {}, max {} ({} captured by both)\n"
             "  the same outcome in {} of {}, the same impacts in {} of {}\n"
             "estimate in {}/error_estimate.csv\n",
             s["samples"].get<int64_t>(), seconds(tc["median"]), seconds(tc["p90"]),
             seconds(tc["max"]), tc["runs"].get<int64_t>(), s["same_outcome"].get<int64_t>(),
             s["runs"].get<int64_t>(), s["same_impacts"].get<int64_t>(), s["runs"].get<int64_t>(),
             out.string());
}

void RunMonteCarlo(const MonteCarloOptions& opts) {
  if (opts.threads < 0) {
    throw UsageError("--threads must be >= 0 (0: the CPUs this process may run on)");
  }
  CheckProgressInterval(opts.progress_interval);
  if (!opts.shard.empty() && !opts.samples.empty()) {
    throw UsageError("--shard and --samples: give one of them");
  }
  if (opts.merge && (!opts.shard.empty() || !opts.samples.empty() || opts.force || opts.mpi)) {
    throw UsageError("--merge combines the shards already run: it takes no --shard, --samples, "
                     "--force or --mpi");
  }
  if (!opts.from.empty() && !opts.merge) throw UsageError("--from is an option of --merge");
  if (opts.error_estimate < 0) {
    throw UsageError(fmt::format(
        "--error-estimate {}: allowed N >= 1 (the samples to run again; 0, the default, runs "
        "none)",
        opts.error_estimate));
  }
  if (opts.wait_lock) common::SetWaitForLocks(true);
  const bool use_mpi = !opts.merge && (opts.mpi || studies::LaunchedByMpi());
  if (opts.error_estimate > 0 && (!opts.shard.empty() || !opts.samples.empty() || use_mpi)) {
    throw UsageError("--error-estimate runs where the study's summaries are written: give it to "
                     "a whole-study run or to --merge, not with --shard, --samples or MPI");
  }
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
  } catch (const common::ParseError& e) {
    // Every rank reads the same file and fails alike: one message is enough.
    if (!root) throw CLI::RuntimeError(kExitUsageError);
    throw UsageError(e.what());
  }
  studies::RunOptions run;
  const ThreadChoice threads = ChooseThreads(opts.threads);
  run.threads = threads.threads;
  run.cancel = &g_interrupted;
  if (mpi && !root) {
    studies::RunStudyMpi(study, nullptr, run, *mpi);
    return;
  }
  std::optional<studies::SampleRange> range;
  try {
    range = ChooseSamples(opts, study);
    if (opts.error_estimate > study.samples()) {
      throw UsageError(fmt::format(
          "--error-estimate {}: allowed 1 <= N <= {} (the study's samples)", opts.error_estimate,
          study.samples()));
    }
  } catch (...) {
    if (mpi) studies::StopMpiWorkers(*mpi);
    throw;
  }

  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path("results") /
                             std::filesystem::path(opts.study).filename().replace_extension("")
                                 .replace_extension("")
                       : std::filesystem::path(opts.out);
  if (opts.merge) {
    RunMerge(opts, study, out);
    if (opts.error_estimate > 0) {
      // The merged folder opened again, as a whole-study run opens it, holds its lock while
      // the estimate writes into it.
      const studies::StudyFolder merged(study, out, /*force=*/false);
      RunErrorEstimate(opts, study, out, run);
    }
    return;
  }
  std::unique_ptr<studies::StudyFolder> folder;
  try {
    folder = std::make_unique<studies::StudyFolder>(study, out, opts.force, range);
  } catch (...) {
    if (mpi) studies::StopMpiWorkers(*mpi);
    throw;
  }
  Progress progress("montecarlo", "samples", !opts.quiet, opts.progress_interval);
  progress.Start(folder->target(), folder->resumed());
  run.progress = [&progress](int64_t done, int64_t) { progress.Update(done); };
  const std::string workers =
      mpi ? fmt::format("{} MPI ranks", mpi->size())
          : fmt::format("{} thread{} ({})", threads.threads, threads.threads == 1 ? "" : "s",
                        threads.why);
  g_interrupted.store(false);
  studies::RunStats stats;
  {
    // SIGINT/SIGTERM (g_interrupted, batch.h): the runner stops handing out samples, drops
    // the ones in flight and the summaries of what finished are written (a later run resumes).
    InterruptGuard guard(/*also_sigterm=*/true);
    stats = mpi ? studies::RunStudyMpi(study, folder.get(), run, *mpi)
                : studies::RunStudy(study, *folder, run);
  }
  progress.Finish();
  // A shard's rows are part of a study: only the merge writes summaries.
  if (!range) studies::WriteSummaries(study, *folder);
  const nlohmann::json summary = studies::StudySummary(study, folder->Rows());
  if (!opts.quiet) PrintResult(study, *folder, stats, summary, workers);
  if (stats.cancelled) {
    fmt::print(stderr,
               "recap: interrupted: {} of {} samples finished; run the same command again to "
               "resume\n",
               summary["finished"].get<int64_t>(), folder->target());
    throw CLI::RuntimeError(130);
  }
  if (opts.error_estimate > 0) RunErrorEstimate(opts, study, out, run);
}

}  // namespace

void RegisterMonteCarlo(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "montecarlo", "Run a Monte-Carlo robustness study: runs.csv, summary.json, summary.md");
  auto opts = std::make_shared<MonteCarloOptions>();
  cmd->add_option("STUDY", opts->study, "Study file (TOML, docs/montecarlo.md)")->required();
  cmd->add_option("--out", opts->out,
                  "Result folder (default: results/<study name>); an existing one resumes");
  cmd->add_option("--threads", opts->threads,
                  "Worker threads (default 0: the CPUs this process may run on, at most "
                  "OMP_NUM_THREADS and SLURM_CPUS_PER_TASK when set)");
  cmd->add_flag("--force", opts->force,
                "Discard the result folder's rows (with --shard: that shard's) and start afresh");
  cmd->add_flag("--mpi", opts->mpi,
                "Cluster mode under mpirun (also chosen when mpirun started recap)");
  cmd->add_flag("--quiet", opts->quiet, "No progress line and no result lines");
  cmd->add_option("--shard", opts->shard,
                  "Run shard K/N only (a contiguous block of samples) into its own rows file; "
                  "'slurm': K and N from the Slurm job array (docs/montecarlo.md)");
  cmd->add_option("--samples", opts->samples,
                  "Run samples A to B - 1 only (A:B), like a shard");
  cmd->add_flag("--merge", opts->merge,
                "Combine the shards' rows files into runs.csv and write the summaries");
  cmd->add_option("--from", opts->from,
                  "With --merge: another folder of the same study whose shards to merge too")
      ->expected(1)
      ->take_all();
  cmd->add_flag("--wait-lock", opts->wait_lock,
                "When another process writes the folder (or shard), wait for it to end "
                "instead of refusing (also RECAP_WAIT_LOCK=1)");
  AddProgressIntervalOption(cmd, opts->progress_interval);
  cmd->add_option("--error-estimate", opts->error_estimate,
                  "After the study, run N samples spread over it again at a hundredth of their "
                  "tolerances: the integration error of t_c and of the impact onsets, into "
                  "error_estimate.csv and error_estimate.json (docs/montecarlo.md)");
  cmd->footer(
      "Each finished sample is appended to runs.csv at once: an interrupted study resumes\n"
      "when run again into the same folder. A study file changed since is refused, and so\n"
      "is a second process writing the same folder (exit status 2, naming the holder).\n"
      "Replay one sample with: recap simulate --study STUDY --sample K");
  cmd->callback([opts] { RunMonteCarlo(*opts); });
}

RECAP_COMMAND(40, RegisterMonteCarlo);

}  // namespace recap::cli
