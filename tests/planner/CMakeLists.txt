file(GLOB planner_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
recap_add_test(planner_test SOURCES ${planner_tests} LIBS recap::planner)
