# recap::studies in-process (statistics, study files, sampling) and `recap montecarlo` run as
# a user runs it (threads, resume after SIGKILL, MPI, replay with `recap simulate --study`).
recap_add_test(studies_test SOURCES statistics_test.cc study_test.cc error_estimate_test.cc
               LIBS recap::studies)
target_compile_definitions(studies_test PRIVATE RECAP_STUDIES_TEST=1)

recap_add_test(montecarlo_test SOURCES montecarlo_test.cc LIBS nlohmann_json::nlohmann_json)
add_dependencies(montecarlo_test recap)
set(montecarlo_mpiexec "")
if(RECAP_WITH_MPI AND TARGET MPI::MPI_CXX AND MPIEXEC_EXECUTABLE)
  set(montecarlo_mpiexec "${MPIEXEC_EXECUTABLE}")
endif()
target_compile_definitions(montecarlo_test PRIVATE
  RECAP_EXECUTABLE="$<TARGET_FILE:recap>" RECAP_MPIEXEC="${montecarlo_mpiexec}")
