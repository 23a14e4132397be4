# recap::reports: HTML/Markdown reports, gnuplot figures and tables made from the result
# folders that recap simulate, tune, estimate and montecarlo write. It reads files only (and
# recomputes drawing geometry with recap::dynamics), so it depends on no solver.
file(GLOB reports_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(recap_reports ${reports_sources})
add_library(recap::reports ALIAS recap_reports)
target_include_directories(recap_reports PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(recap_reports
  PUBLIC recap::tuning recap::planner recap::dynamics recap::common nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt)
