# recap::common: the CSV reader/writer (RFC 4180) and the diagnostics.
recap_add_test(common_test SOURCES csv_test.cc format_test.cc LIBS recap::common)
