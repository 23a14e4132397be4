recap_add_test(reports_test SOURCES report_test.cc LIBS recap::reports recap::planner)
recap_add_test(reports_browser_test SOURCES browser_test.cc LIBS)
target_compile_definitions(reports_browser_test PRIVATE RECAP_BINARY="$<TARGET_FILE:recap>")
add_dependencies(reports_browser_test recap)
