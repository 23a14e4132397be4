// The cluster mode of `recap montecarlo`: `mpirun -np N recap montecarlo --mpi ...`.
//
//   MpiSession mpi(&argc, &argv);          // MPI_Init ... MPI_Finalize
//   if (mpi.rank() == 0) {
//     StudyFolder folder(study, out, force);   // only rank 0 touches the folder
//     RunStudyMpi(study, &folder, options, mpi);
//   } else {
//     RunStudyMpi(study, nullptr, options, mpi);
//   }
//
// Rank 0 hands out one sample index at a time to whichever worker asks next (dynamic load
// balancing: a worker that drew short runs simply asks more often) and appends the rows the
// workers send back, so runs.csv, resume and the summaries work exactly as in the threaded
// mode and, since a sample's result depends on (study, index) only, hold the same numbers.
// Rank 0 runs captures too, on a second thread, while its main thread coordinates: it polls
// for worker messages with MPI_Iprobe and sleeps 1 ms in between, because a blocking MPI
// call spins on a core (Open MPI, MPICH). So with N ranks N captures run and the
// coordinator costs next to nothing: start one rank per core. Every rank reads the study
// file itself, so it must be visible to all of them.
//
// Built only with RECAP_WITH_MPI and MPI found; otherwise MpiBuilt() is false and the
// functions below throw std::runtime_error.
#pragma once

#include "recap/studies/runner.h"
#include "recap/studies/study.h"

namespace recap::studies {

bool MpiBuilt();
// True when this process was started by mpirun/mpiexec (Open MPI, MPICH or Slurm's PMI
// environment variables are set).
bool LaunchedByMpi();

class MpiSession {
 public:
  MpiSession();   // MPI_Init_thread (funneled: only the main thread calls MPI)
  ~MpiSession();  // MPI_Finalize
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  int rank_ = 0, size_ = 1;
};

// Rank 0 passes its folder and gets the statistics; workers pass nullptr and return when
// rank 0 sends them home. If rank 0 fails (an I/O error), it stops every worker first and
// then rethrows. With a single rank this is RunStudy.
RunStats RunStudyMpi(const Study& study, StudyFolder* folder, const RunOptions& options,
                     const MpiSession& session);
// Rank 0, when it cannot start the study (a refused folder): sends every worker home.
void StopMpiWorkers(const MpiSession& session);

}  // namespace recap::studies
