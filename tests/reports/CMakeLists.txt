# reports_test: the report of a short run made through the library, and the checkers
# (report_checks.h) shown to reject broken HTML and LaTeX. reports_sections_test: the tune,
# estimate and montecarlo sections, from small result folders made with the recap binary.
# reports_browser_test: headless Chromium renders the report. The HTML checks need xmllint
# (Debian package libxml2-utils).
recap_add_test(reports_test SOURCES report_test.cc checks_test.cc report_checks.cc latex_checks.cc
               LIBS recap::reports recap::planner nlohmann_json::nlohmann_json)
recap_add_test(reports_sections_test SOURCES sections_test.cc report_checks.cc latex_checks.cc
               LIBS recap::reports nlohmann_json::nlohmann_json)
target_compile_definitions(reports_sections_test PRIVATE RECAP_BINARY="$<TARGET_FILE:recap>")
add_dependencies(reports_sections_test recap)
recap_add_test(reports_browser_test SOURCES browser_test.cc LIBS)
target_compile_definitions(reports_browser_test PRIVATE RECAP_BINARY="$<TARGET_FILE:recap>")
add_dependencies(reports_browser_test recap)
