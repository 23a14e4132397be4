recap_add_test(integrators_test
  SOURCES integrators_test.cc options_test.cc
  LIBS recap::integrators)
# Own executable: it replaces the global operator new to count allocations.
recap_add_test(integrators_allocation_test
  SOURCES allocation_test.cc
  LIBS recap::integrators)
