# The Python module from Python (unittest), run with the interpreter it was built for
# (Python3_EXECUTABLE: Debian's /usr/bin/python3, not whatever python3 is first on PATH).
# One CTest test per test class, so that ctest -j runs them side by side.
if(NOT TARGET recap_python)
  return()
endif()
set(recap_python_tests
  test_simulate.SimulateMatchesTheCli
  test_simulate.BadInputRaisesNamingTheKey
  test_simulate.ThreadsRunSimulationsInParallel
  test_studies.MonteCarloMatchesTheCli
  test_studies.CtrlCStopsCleanly
  test_studies.TuneMatchesTheCli
  test_studies.EstimateMatchesTheCli)
foreach(test ${recap_python_tests})
  add_test(NAME python.${test}
           COMMAND ${Python3_EXECUTABLE} -B -m unittest -v ${test}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.${test} PROPERTIES
    TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:recap_python>;RECAP_EXECUTABLE=$<TARGET_FILE:recap>;RECAP_SOURCE_DIR=${PROJECT_SOURCE_DIR};OPENBLAS_NUM_THREADS=1")
endforeach()
