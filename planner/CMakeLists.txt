# recap::planner: scenarios, the repeated-impact capture controller, the simulator that
# couples dynamics, controller and integrator, and offline tuning (over recap::optimization).
file(GLOB planner_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(recap_planner ${planner_sources})
add_library(recap::planner ALIAS recap_planner)
target_include_directories(recap_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(recap_planner
  PUBLIC recap::common recap::dynamics recap::integrators recap::optimization
         nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres tomlplusplus::tomlplusplus fmt::fmt Threads::Threads)
