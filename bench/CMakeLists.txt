# Google Benchmarks: timing lives here, never in tests (docs/performance.md).
function(recap_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark benchmark::benchmark_main)
endfunction()

file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cc)
if(bench_sources)
  add_executable(recap_benchmarks ${bench_sources})
  target_link_libraries(recap_benchmarks PRIVATE recap::planner benchmark::benchmark benchmark::benchmark_main)
endif()
