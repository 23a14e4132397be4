# libFuzzer targets (RECAP_BUILD_FUZZ=ON with CC=clang CXX=clang++; docs/reliability.md).
# Every library is built with -fsanitize=fuzzer-no-link plus ASan/UBSan so that libFuzzer sees
# the parsers' coverage; each target links -fsanitize=fuzzer. scripts/fuzz runs them. Their
# corpora live in tests/fuzz_corpus/<target>/ and are replayed by tests/reliability in CI.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RECAP_BUILD_FUZZ needs clang: configure with CC=clang CXX=clang++")
endif()

function(recap_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE RECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

recap_add_fuzzer(scenario_fuzzer LIBS recap::planner)
recap_add_fuzzer(set_fuzzer LIBS recap::planner)
recap_add_fuzzer(observation_log_fuzzer LIBS recap::estimation nlohmann_json::nlohmann_json)
