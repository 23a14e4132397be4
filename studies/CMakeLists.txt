# recap::studies: Monte-Carlo robustness studies (docs/montecarlo.md). Study files, the
# distributions and per-sample seeding, the parallel runner with resume, the statistics of
# summary.json, and (with RECAP_WITH_MPI and MPI found) the cluster mode.
find_package(OpenMP REQUIRED COMPONENTS CXX)
set(studies_sources
  ${CMAKE_CURRENT_SOURCE_DIR}/src/study.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/statistics.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/runner.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/runs_csv.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/study_folder.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/merge_shards.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/summary.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/error_estimate.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/mpi_runner.cc)
add_library(recap_studies ${studies_sources})
add_library(recap::studies ALIAS recap_studies)
target_include_directories(recap_studies PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The real MPI goes before recap::planner (and so before Ipopt's fake MPI symbols,
# DEPENDENCIES.md pitfall 5).
set(studies_mpi)
if(RECAP_WITH_MPI AND TARGET MPI::MPI_CXX)
  set(studies_mpi MPI::MPI_CXX)
  target_compile_definitions(recap_studies PRIVATE RECAP_STUDIES_WITH_MPI=1)
endif()
target_link_libraries(recap_studies
  PUBLIC ${studies_mpi} recap::planner recap::common nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt OpenMP::OpenMP_CXX Threads::Threads)
