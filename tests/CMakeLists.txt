# One GoogleTest executable per library; CTest discovers every test case.
# recap_add_test(<name> SOURCES <files...> LIBS <targets...>)
function(recap_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    RECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RECAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

# The counting allocator of tests/support/allocation_counter.h: an allocation test links it into
# an executable of its own (it replaces malloc, or operator new, for the whole process).
add_library(recap_test_allocation_counter OBJECT support/allocation_counter.cc)
target_include_directories(recap_test_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

foreach(suite common dynamics integrators optimization planner estimation studies tuning reports cli
              python reliability)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()
