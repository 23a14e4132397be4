recap_add_test(reports_test SOURCES report_test.cc LIBS recap::reports recap::planner)
