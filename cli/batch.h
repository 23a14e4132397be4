// What the commands share for running on a cluster node or in a batch job: the default
// thread count from the allocation, and progress output that suits a terminal and a job log.
//
//   const ThreadChoice threads = ChooseThreads(opts.threads);   // --threads 0: the allocation
//   Progress progress("montecarlo", "samples", !opts.quiet, opts.progress_interval);
//   progress.Start(total, resumed);          // totals count what an earlier run finished
//   progress.Update(done_now);               // after each finished item (one thread at a time)
//   progress.Finish();
//   InterruptGuard guard(/*also_sigterm=*/true);   // Ctrl-C sets g_interrupted meanwhile
//
// On a terminal Progress redraws one line (a bar, the percentage, the rate and the ETA) at
// most 4 times a second. Otherwise (a log file, a pipe, mpirun's forwarded stderr) it writes
// a plain line every `interval` seconds, so a batch log shows the job is alive and how far
// it got. Both go to stderr; stdout keeps the results.
#ifndef RECAP_CLI_BATCH_H_
#define RECAP_CLI_BATCH_H_

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "recap/studies/runner.h"

namespace recap::cli {

// A positive integer from an environment variable, or 0 when unset or not one. For
// OMP_NUM_THREADS ("4" or a nested list "4,2") the first level counts.
inline int PositiveFromEnvironment(const char* name) {
  const char* text = std::getenv(name);
  if (text == nullptr) return 0;
  int value = 0;
  const char* end = text + std::char_traits<char>::length(text);
  const auto r = std::from_chars(text, end, value);
  if (r.ec != std::errc() || (r.ptr != end && *r.ptr != ',') || value <= 0) return 0;
  return value;
}

struct ThreadChoice {
  int threads = 1;
  std::string why;  // "--threads", "the CPUs it may run on", "OMP_NUM_THREADS=2", ...
};

// --threads N (N > 0) wins. Otherwise the CPUs this process may run on (sched_getaffinity:
// taskset, cgroup cpusets, Slurm's binding), capped by OMP_NUM_THREADS and
// SLURM_CPUS_PER_TASK when they are set: an allocation is never oversubscribed.
inline ThreadChoice ChooseThreads(int requested) {
  if (requested > 0) return {requested, "--threads"};
  ThreadChoice choice{studies::AvailableCpus(), "the CPUs it may run on"};
  for (const char* name : {"OMP_NUM_THREADS", "SLURM_CPUS_PER_TASK"}) {
    const int cap = PositiveFromEnvironment(name);
    if (cap > 0 && cap < choice.threads) {
      choice = {cap, fmt::format("{}={}", name, cap)};
    }
  }
  return choice;
}

// Set by the signals an InterruptGuard catches (one command runs in a process): the command
// hands it to the libraries as their cancel flag, stops, writes what finished and exits.
inline std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);
inline void OnInterrupt(int) { g_interrupted.store(true); }

// While it lives, SIGINT (Ctrl-C) and with `also_sigterm` SIGTERM (a batch system's stop)
// set g_interrupted instead of ending the process; the previous handlers come back after.
class InterruptGuard {
 public:
  explicit InterruptGuard(bool also_sigterm) : also_sigterm_(also_sigterm) {
    previous_int_ = std::signal(SIGINT, OnInterrupt);
    if (also_sigterm_) previous_term_ = std::signal(SIGTERM, OnInterrupt);
  }
  ~InterruptGuard() {
    std::signal(SIGINT, previous_int_);
    if (also_sigterm_) std::signal(SIGTERM, previous_term_);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  bool also_sigterm_;
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

inline std::string Duration(double seconds) {
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, (s / 60) % 60);
  if (s >= 60) return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}s", s);
}

class Progress {
 public:
  // `what` names the command in log lines, `unit` the items ("samples", "evaluations").
  Progress(std::string what, std::string unit, bool enabled, double interval)
      : what_(std::move(what)),
        unit_(std::move(unit)),
        enabled_(enabled),
        terminal_(isatty(STDERR_FILENO) != 0),
        interval_(interval) {}

  // `total` items in all, `resumed` of them finished before this run.
  void Start(int64_t total, int64_t resumed) {
    total_ = total;
    resumed_ = resumed;
    start_ = last_ = std::chrono::steady_clock::now();
  }

  // `done` items finished in this run so far; `detail` is appended (e.g. the best so far).
  void Update(int64_t done, const std::string& detail = {}) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    const double since_last = std::chrono::duration<double>(now - last_).count();
    const bool last_one = resumed_ + done >= total_;
    if (terminal_ ? (since_last < 0.25 && !last_one) : since_last < interval_) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
    const int64_t finished = resumed_ + done;
    const double fraction =
        total_ > 0 ? std::min(1.0, static_cast<double>(finished) / static_cast<double>(total_))
                   : 1.0;
    const std::string eta =
        rate > 0 ? Duration(static_cast<double>(total_ - finished) / rate) : std::string("-");
    const std::string resumed =
        resumed_ > 0 ? fmt::format(", {} resumed", resumed_) : std::string();
    const std::string extra = detail.empty() ? std::string() : "  " + detail;
    if (terminal_) {
      constexpr int kWidth = 24;
      const int filled = static_cast<int>(fraction * kWidth);
      fmt::print(stderr, "\r[{}{}] {:5.1f}%  {}/{} {}{}  {:.2f}/s  ETA {}{}   ",
                 std::string(static_cast<size_t>(filled), '#'),
                 std::string(static_cast<size_t>(kWidth - filled), '-'), 100 * fraction, finished,
                 total_, unit_, resumed, rate, eta, extra);
      shown_ = true;
    } else {
      fmt::print(stderr, "recap {}: {}/{} {} ({:.1f}%{}), {:.2f}/s, elapsed {}, ETA {}{}\n", what_,
                 finished, total_, unit_, 100 * fraction, resumed, rate, Duration(elapsed), eta,
                 extra);
    }
    std::fflush(stderr);
  }

  void Finish() {
    if (shown_) fmt::print(stderr, "\n");
    shown_ = false;
  }

 private:
  std::string what_, unit_;
  bool enabled_, terminal_;
  double interval_;
  bool shown_ = false;
  int64_t total_ = 0, resumed_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_{};
};

}  // namespace recap::cli

#endif  // RECAP_CLI_BATCH_H_
