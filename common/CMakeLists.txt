# recap::common: the ground floor every layer may use (docs/architecture.md). Atomic writes,
# result folders and their locks, number formatting, the version, diagnostics with
# file:line:col, unit constants and the one CSV reader/writer (RFC 4180). It knows nothing of
# robots, integrators or solvers.
file(GLOB common_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(recap_common ${common_sources})
add_library(recap::common ALIAS recap_common)
target_include_directories(recap_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(recap_common PUBLIC cxx_std_20)
target_link_libraries(recap_common PRIVATE fmt::fmt)
target_compile_definitions(recap_common PRIVATE RECAP_VERSION="${PROJECT_VERSION}")
