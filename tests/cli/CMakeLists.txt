# The recap executable, run as a user runs it, and the layer rule of docs/architecture.md.
recap_add_test(cli_test SOURCES cli_test.cc)
target_compile_definitions(cli_test PRIVATE
  RECAP_EXECUTABLE="$<TARGET_FILE:recap>" RECAP_EXPECTED_VERSION="${PROJECT_VERSION}"
  RECAP_EXPECTED_PGO="${RECAP_PGO}"
  RECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RECAP_SYSTEM_LIBDIR="/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}")
add_dependencies(cli_test recap)

add_test(NAME check_layers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers)
add_test(NAME check_layers_self_test COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers --self-test)

# `recap bench --smoke` (about 15 s; "slow": the sanitizer pass skips it).
add_executable(bench_smoke_test bench_smoke_test.cc)
target_link_libraries(bench_smoke_test PRIVATE GTest::gtest GTest::gtest_main
  nlohmann_json::nlohmann_json)
target_compile_definitions(bench_smoke_test PRIVATE RECAP_EXECUTABLE="$<TARGET_FILE:recap>")
add_dependencies(bench_smoke_test recap)
gtest_discover_tests(bench_smoke_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS slow)
