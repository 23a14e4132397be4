// The one CSV reader and writer of recap (RFC 4180), for every CSV file it writes or reads:
// runs.csv, timeseries.csv, events.csv, history.csv, observation logs, report tables.
//
//   std::string text = CsvLine({"sample", "message"}) + CsvLine({"3", "step failed, h = 0"});
//   // "sample,message\n3,\"step failed, h = 0\"\n"
//   for (const CsvRecord& r : ReadCsv(text, "runs.csv")) ... r.fields[1] ... r.line ...
//
// Reading follows RFC 4180: fields separated by commas, records by line breaks (LF or
// CRLF); a field in double quotes may hold commas, line breaks and double quotes (written
// twice: ""). On top of the RFC: empty lines between records are skipped (a record is never
// empty), the last record may lack its line break, and two options for hand-written files
// (observation logs): `comments` skips lines that start with '#' between records, `trim`
// drops spaces and tabs around a field (inside quotes they stay). Malformed quoting is an
// error, a common::ParseError "file:line:col: ..." at the offending character: a double
// quote inside an unquoted field, text after a closing quote, a quoted field never closed.
// Columns count bytes. The number of fields per record is the caller's to check.
//
// Writing quotes a field only when it must (a comma, double quote, CR or LF in it), so files
// without such text are plain comma-joined lines, as before. Why not a library: Debian 12's
// libcsv (3.0.3, 2013) reports no line or column for an error, quotes every field it writes
// (every cell of every file would change), and trims spaces unless told otherwise; this
// reader is ~150 lines, tested in tests/common/csv_test.cc.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "recap/common/diagnostics.h"

namespace recap::common {

struct CsvReadOptions {
  bool comments = false;  // skip lines that start with '#' between records
  bool trim = false;      // drop spaces and tabs around fields
};

struct CsvRecord {
  std::vector<std::string> fields;
  int line = 0;  // the (1-based) line the record starts on
};

// Calls `record` for each record of `text` in order; `source` names the file in errors.
// Throws ParseError for malformed quoting (see above).
void ForEachCsvRecord(std::string_view text, const std::string& source,
                      const CsvReadOptions& options,
                      const std::function<void(const CsvRecord&)>& record);

// Every record of `text`.
std::vector<CsvRecord> ReadCsv(std::string_view text, const std::string& source,
                               const CsvReadOptions& options = {});

// The records of a file that may end in a torn record (a file being appended to, or one
// whose writer was killed mid-line): the last record counts only when its line break was
// written. `length` is where the complete records end (bytes); text beyond it is the torn
// record, or empty lines. Malformed quoting before the end is an error as in ReadCsv.
struct CsvCompleteRecords {
  std::vector<CsvRecord> records;
  size_t length = 0;
};
CsvCompleteRecords ReadCompleteCsvRecords(std::string_view text, const std::string& source,
                                          const CsvReadOptions& options = {});

// `text` as one field: unchanged, or in double quotes (its double quotes doubled) when it
// holds a comma, a double quote, CR or LF.
std::string CsvField(std::string_view text);
// The fields joined by commas, each through CsvField, and a line break ("\n").
std::string CsvLine(const std::vector<std::string>& fields);

}  // namespace recap::common
