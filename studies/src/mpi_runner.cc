#include "recap/studies/mpi_runner.h"

#include <chrono>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#ifdef RECAP_STUDIES_WITH_MPI
#include <mpi.h>
#endif

#include "runner_internal.h"

namespace recap::studies {

bool LaunchedByMpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(name)) return true;
  }
  return false;
}

#ifdef RECAP_STUDIES_WITH_MPI

using internal::SteadySeconds;

namespace {

constexpr int kTagResult = 1;  // worker -> rank 0: "" (first request) or a runs.csv line
constexpr int kTagWork = 2;    // rank 0 -> worker: a sample index, or -1: stop
constexpr int64_t kStop = -1;

void Check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw std::runtime_error(std::string("MPI error in ") + what);
}

// The next worker message, if one has arrived: who sent it (or -1) and the text.
//
// Why not MPI_Probe: Open MPI (and MPICH) wait in a blocking call by spinning on the
// network, so a coordinator blocked in MPI_Probe burns a whole core doing nothing. Polling
// with MPI_Iprobe and sleeping in between costs a few microseconds per millisecond, and a
// reply is at most `kIdleSleep` late, against capture runs of 0.1 to 10 s.
constexpr auto kIdleSleep = std::chrono::milliseconds(1);

int PollResult(std::string& text) {
  int flag = 0;
  MPI_Status status;
  Check(MPI_Iprobe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
  if (!flag) return -1;
  int count = 0;
  Check(MPI_Get_count(&status, MPI_CHAR, &count), "MPI_Get_count");
  text.assign(static_cast<size_t>(count), '\0');
  Check(MPI_Recv(text.data(), count, MPI_CHAR, status.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "MPI_Recv");
  return status.MPI_SOURCE;
}

int ReceiveResult(std::string& text) {
  for (;;) {
    const int worker = PollResult(text);
    if (worker >= 0) return worker;
    std::this_thread::sleep_for(kIdleSleep);
  }
}

void SendWork(int worker, int64_t sample) {
  Check(MPI_Send(&sample, 1, MPI_INT64_T, worker, kTagWork, MPI_COMM_WORLD), "MPI_Send");
}

RunStats RunWorker(const Study& study) {
  RunStats stats;
  std::string message;  // empty: the first request
  for (;;) {
    Check(MPI_Send(message.data(), static_cast<int>(message.size()), MPI_CHAR, 0, kTagResult,
                   MPI_COMM_WORLD),
          "MPI_Send");
    int64_t sample = kStop;
    Check(MPI_Recv(&sample, 1, MPI_INT64_T, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
          "MPI_Recv");
    if (sample == kStop) return stats;
    message = FormatRow(RunSample(study, sample));
    message.pop_back();  // the newline: rank 0 adds it back through FormatRow
    ++stats.ran;
  }
}

}  // namespace

bool MpiBuilt() { return true; }

MpiSession::MpiSession() {
  int initialized = 0;
  MPI_Initialized(&initialized);
  // Funneled: rank 0 runs captures on a second thread, but only its main thread calls MPI.
  int provided = 0;
  if (!initialized)
    Check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}

void StopMpiWorkers(const MpiSession& session) {
  if (session.rank() != 0) return;
  std::string ignored;  // (ReceiveResult polls: rank 0 does not spin while workers start)
  for (int remaining = session.size() - 1; remaining > 0; --remaining) {
    SendWork(ReceiveResult(ignored), kStop);
  }
}

RunStats RunStudyMpi(const Study& study, StudyFolder* folder, const RunOptions& options,
                     const MpiSession& session) {
  if (session.rank() != 0) return RunWorker(study);
  if (!folder) throw std::invalid_argument("RunStudyMpi: rank 0 needs the result folder");
  if (session.size() == 1) return RunStudy(study, *folder, options);

  const double start = SteadySeconds();
  const std::vector<int64_t> pending = folder->Pending();
  const int64_t total = static_cast<int64_t>(pending.size());
  const size_t keys = study.keys().size();
  const auto cancelled = [&options] { return options.cancel && options.cancel->load(); };

  // Shared by the main thread (MPI, the coordinator) and rank 0's own capture thread.
  std::mutex mutex;
  size_t next = 0;
  int64_t finished = 0;
  std::exception_ptr failure;
  const auto take = [&]() -> int64_t {
    std::lock_guard<std::mutex> lock(mutex);
    if (next >= pending.size() || failure || cancelled()) return kStop;
    return pending[next++];
  };
  const auto record = [&](const RunRow& row) {
    std::lock_guard<std::mutex> lock(mutex);
    if (failure) return;
    try {
      folder->Append(row);
      ++finished;
      if (options.progress) options.progress(finished, total);
    } catch (...) {
      failure = std::current_exception();
    }
  };

  // Rank 0 captures too, one sample at a time like every worker rank: with N ranks, N
  // captures run and the coordinator below sleeps between messages.
  std::thread local([&] {
    for (int64_t sample = take(); sample != kStop; sample = take()) {
      const RunRow row = RunSample(study, sample, options.cancel);
      if (cancelled()) break;  // possibly cut short: run it next time
      record(row);
    }
  });

  std::string text;
  for (int active = session.size() - 1; active > 0;) {
    const int worker = ReceiveResult(text);
    if (!text.empty()) {
      RunRow row;
      try {
        row = ParseRow(text, keys);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
      }
      if (!row.outcome.empty()) record(row);
    }
    const int64_t sample = take();
    SendWork(worker, sample);
    if (sample == kStop) --active;
  }
  local.join();
  folder->Sync();
  if (failure) std::rethrow_exception(failure);
  RunStats stats;
  stats.ran = finished;
  stats.wall_time = SteadySeconds() - start;
  stats.cancelled = cancelled();
  return stats;
}

#else  // built without MPI

namespace {
[[noreturn]] void NoMpi() {
  throw std::runtime_error(
      "this recap was built without MPI (configure with -DRECAP_WITH_MPI=ON and an MPI "
      "installation such as libopenmpi-dev)");
}
}  // namespace

bool MpiBuilt() { return false; }
MpiSession::MpiSession() { NoMpi(); }
MpiSession::~MpiSession() = default;
void StopMpiWorkers(const MpiSession&) { NoMpi(); }
RunStats RunStudyMpi(const Study&, StudyFolder*, const RunOptions&, const MpiSession&) { NoMpi(); }

#endif

}  // namespace recap::studies
