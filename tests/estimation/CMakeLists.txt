# Fast checks of the pieces (parser, interpolation, derivatives, rejection of a log without
# impacts) run everywhere; the fits to simulated logs take a few seconds each in Release
# and carry the label "slow" so that the sanitizer pass can skip them (scripts/test).
recap_add_test(estimation_test
  SOURCES observations_test.cc window_model_test.cc
  LIBS recap::estimation recap::planner)

add_executable(estimation_fit_test fit_test.cc)
target_link_libraries(estimation_fit_test PRIVATE recap::estimation recap::planner
  GTest::gtest GTest::gtest_main)
gtest_discover_tests(estimation_fit_test DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 900 LABELS slow)
