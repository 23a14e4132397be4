#include "recap/studies/mpi_runner.h"

#include <chrono>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#ifdef RECAP_STUDIES_WITH_MPI
#include <mpi.h>
#endif

namespace recap::studies {

bool LaunchedByMpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(name)) return true;
  }
  return false;
}

#ifdef RECAP_STUDIES_WITH_MPI

namespace {

constexpr int kTagResult = 1;  // worker -> rank 0: "" (first request) or a runs.csv line
constexpr int kTagWork = 2;    // rank 0 -> worker: a sample index, or -1: stop
constexpr int64_t kStop = -1;

void Check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw std::runtime_error(std::string("MPI error in ") + what);
}

// Receives the next worker message: who sent it and the text.
int ReceiveResult(std::string& text) {
  MPI_Status status;
  Check(MPI_Probe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &status), "MPI_Probe");
  int count = 0;
  Check(MPI_Get_count(&status, MPI_CHAR, &count), "MPI_Get_count");
  text.assign(static_cast<size_t>(count), '\0');
  Check(MPI_Recv(text.data(), count, MPI_CHAR, status.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "MPI_Recv");
  return status.MPI_SOURCE;
}

void SendWork(int worker, int64_t sample) {
  Check(MPI_Send(&sample, 1, MPI_INT64_T, worker, kTagWork, MPI_COMM_WORLD), "MPI_Send");
}

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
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
  if (!initialized) Check(MPI_Init(nullptr, nullptr), "MPI_Init");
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
  std::string ignored;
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
  size_t next = 0;
  RunStats stats;
  std::exception_ptr failure;
  std::string text;
  for (int active = session.size() - 1; active > 0;) {
    const int worker = ReceiveResult(text);
    if (!text.empty() && !failure) {
      try {
        folder->Append(ParseRow(text, keys));
        ++stats.ran;
        if (options.progress) options.progress(stats.ran, total);
      } catch (...) {
        failure = std::current_exception();
      }
    }
    const bool cancelled = options.cancel && options.cancel->load();
    if (next < pending.size() && !failure && !cancelled) {
      SendWork(worker, pending[next++]);
    } else {
      SendWork(worker, kStop);
      --active;
    }
  }
  folder->Sync();
  if (failure) std::rethrow_exception(failure);
  stats.wall_time = SteadySeconds() - start;
  stats.cancelled = options.cancel && options.cancel->load();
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
