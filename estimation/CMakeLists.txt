# recap::estimation: fits the target's mass, inertia and friction (and optionally the
# contact's stiffness and damping) to an observation log, with Ceres (docs/estimation.md).
file(GLOB estimation_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(recap_estimation ${estimation_sources})
add_library(recap::estimation ALIAS recap_estimation)
target_include_directories(recap_estimation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(recap_estimation
  PUBLIC recap::common recap::dynamics Ceres::ceres nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt)
