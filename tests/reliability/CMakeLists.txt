# Reliability (docs/reliability.md): bad input, interrupted writes, numerical faults, and the
# replay of the fuzz corpora. The process tests run the real recap binary.
recap_add_test(reliability_test
  SOURCES bad_input_test.cc interrupted_write_test.cc fault_test.cc folder_lock_test.cc
  LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(reliability_test PRIVATE RECAP_EXECUTABLE="$<TARGET_FILE:recap>")
add_dependencies(reliability_test recap)

# One replayer per libFuzzer target: the target's source, compiled with the normal compiler.
foreach(target scenario_fuzzer set_fuzzer observation_log_fuzzer)
  if(target STREQUAL "observation_log_fuzzer")
    set(libs recap::estimation nlohmann_json::nlohmann_json)
    set(suite ObservationLogFuzzerCorpus)
  elseif(target STREQUAL "set_fuzzer")
    set(libs recap::planner)
    set(suite SetFuzzerCorpus)
  else()
    set(libs recap::planner)
    set(suite ScenarioFuzzerCorpus)
  endif()
  recap_add_test(${target}_replay
    SOURCES ${PROJECT_SOURCE_DIR}/fuzz/${target}.cc fuzz_replay_test.cc LIBS ${libs})
  target_compile_definitions(${target}_replay PRIVATE
    RECAP_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz_corpus/${target}" RECAP_FUZZ_SUITE=${suite})
endforeach()
