file(GLOB planner_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
list(FILTER planner_tests EXCLUDE REGEX "capture_ode_.*_test.cc$")
recap_add_test(planner_test SOURCES ${planner_tests} LIBS recap::planner)
# The capture ODE's internals (planner/src/capture_ode.h): its exact Jacobian.
recap_add_test(capture_ode_test SOURCES capture_ode_jacobian_test.cc LIBS recap::planner Ceres::ceres)
target_include_directories(capture_ode_test PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
# Own executable: the counting allocator replaces malloc for the whole process.
recap_add_test(capture_ode_allocation_test SOURCES capture_ode_allocation_test.cc
               LIBS recap::planner Ceres::ceres recap_test_allocation_counter)
target_include_directories(capture_ode_allocation_test PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
# smallest_singular_value_test.cc reads planner/src/smallest_singular_value.h.
target_include_directories(planner_test PRIVATE ${PROJECT_SOURCE_DIR}/planner/src)
