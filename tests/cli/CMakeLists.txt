# The recap executable, run as a user runs it, and the layer rule of docs/architecture.md.
recap_add_test(cli_test SOURCES cli_test.cc)
target_compile_definitions(cli_test PRIVATE
  RECAP_EXECUTABLE="$<TARGET_FILE:recap>" RECAP_EXPECTED_VERSION="${PROJECT_VERSION}"
  RECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_test recap)

add_test(NAME check_layers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers)
add_test(NAME check_layers_self_test COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers --self-test)
