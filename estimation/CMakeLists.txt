# recap::estimation: fits the target's mass, inertia and friction (and optionally the
# contact's stiffness and damping) to an observation log, with Ceres (docs/estimation.md).
file(GLOB estimation_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(recap_estimation ${estimation_sources})
add_library(recap::estimation ALIAS recap_estimation)
target_include_directories(recap_estimation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(recap_estimation
  PUBLIC recap::common recap::dynamics Ceres::ceres nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt)
# No unity build here (CI's scripts/test builds with CMAKE_UNITY_BUILD): joined into one
# translation unit, several sources instantiate the residual on ceres::Jet<double, 11>, GCC
# stops inlining the Jet products into that copy of the contact model, and the linker keeps
# it: the bench's estimate took 4.78 s against 4.15 s. Apart, it is 4.11 s, for about 8 s
# more compile time on 2 cores. The sanitizer build, whose speed does not matter, keeps the
# unity build's shorter compile.
if(NOT RECAP_SANITIZE)
  set_target_properties(recap_estimation PROPERTIES UNITY_BUILD OFF)
endif()
