# recap::tuning: offline tuning of the capture controller's parameters (docs/tuning.md), over
# a scenario or over a study's uncertainty (recap::studies: its sampler, seeds and parallel
# engine), on the minimiser of recap::planner (optimizers.h).
add_library(recap_tuning
  ${CMAKE_CURRENT_SOURCE_DIR}/src/tuning.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/tuning_io.cc)
add_library(recap::tuning ALIAS recap_tuning)
target_include_directories(recap_tuning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(recap_tuning
  PUBLIC recap::studies recap::planner recap::optimization recap::common nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt)
