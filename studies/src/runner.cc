// Running a study (runner.h): one sample's capture, the shards' sample ranges, the
// parallel loop over samples and the run of a folder's pending samples. The rows of runs.csv
// are runs_csv.cc's, the folder study_folder.cc's and the merge merge_shards.cc's.
#include "recap/studies/runner.h"

#include <sched.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <fmt/format.h>
#include <stdexcept>
#include <thread>

#include "recap/planner/metrics.h"
#include "recap/planner/simulator.h"
#include "runner_internal.h"

namespace recap::studies {
using internal::SteadySeconds;

namespace internal {

std::optional<planner::Scenario> SampleScenario(const Study& study,
                                                const std::vector<double>& values,
                                                std::string* why) {
  try {
    return study.Resolve(values).Build();
  } catch (const std::exception& e) {
    *why = e.what();
    return std::nullopt;
  }
}

}  // namespace internal

RunRow RunSample(const Study& study, int64_t sample, const std::atomic<bool>* cancel) {
  RunRow row;
  row.sample = sample;
  row.seed = SampleSeed(study.seed(), sample);
  row.values = study.Draw(sample);
  const double start = SteadySeconds();
  const std::optional<planner::Scenario> scenario =
      internal::SampleScenario(study, row.values, &row.message);
  if (!scenario) {
    row.outcome = kInvalidOutcome;
    row.metrics.assign(MetricColumns().size(), NAN);
    row.wall_time = SteadySeconds() - start;
    return row;
  }
  const planner::RunResult result =
      planner::Simulate(*scenario, internal::SampleSimulationOptions(cancel));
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

}  // namespace recap::studies
