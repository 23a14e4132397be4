recap_add_test(integrators_test
  SOURCES accuracy_test.cc events_test.cc failures_test.cc quadratures_test.cc restarts_test.cc
    options_test.cc
  LIBS recap::integrators)
# Own executable: the counting allocator replaces malloc for the whole process.
recap_add_test(integrators_allocation_test
  SOURCES allocation_test.cc
  LIBS recap::integrators recap_test_allocation_counter)
# The compiled SUNDIALS operations (integrators/src/compiled_sundials_ops.h) against the
# library's own serial and dense implementations.
recap_add_test(compiled_sundials_ops_test
  SOURCES compiled_sundials_ops_test.cc
  LIBS recap::integrators SUNDIALS::nvecserial SUNDIALS::sunmatrixdense)
target_include_directories(compiled_sundials_ops_test PRIVATE ${PROJECT_SOURCE_DIR}/integrators/src)
recap_add_test(small_dense_solver_test
  SOURCES small_dense_solver_test.cc
  LIBS recap::integrators SUNDIALS::nvecserial SUNDIALS::sunmatrixdense)
target_include_directories(small_dense_solver_test PRIVATE ${PROJECT_SOURCE_DIR}/integrators/src)
