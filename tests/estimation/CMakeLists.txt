file(GLOB estimation_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
# The tests simulate the paper's scenario to get logs with known truth, hence recap::planner.
recap_add_test(estimation_test SOURCES ${estimation_tests} LIBS recap::estimation recap::planner)
