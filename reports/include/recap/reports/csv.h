// The CSV files recap writes as a table: a header row, then the records, read by the one
// RFC 4180 reader (recap/common/csv.h; quoted fields may hold commas, quotes, line breaks).
//
//   CsvTable t = ReadCsvFile("results/paper-simulation/timeseries.csv");
//   int c = t.Column("t_s");                  // -1 when absent
//   double t0 = t.Number(0, c);               // NaN for an empty or non-numeric field
//
// Column names carry their units (t_s, force_x_N): the report uses them to label axes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace recap::reports {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  int Column(const std::string& name) const;  // -1 when absent
  bool Has(const std::string& name) const { return Column(name) >= 0; }
  // The field as a number; NaN when empty, non-numeric or out of range.
  double Number(size_t row, int column) const;
  const std::string& Text(size_t row, int column) const;
  std::vector<double> NumberColumn(const std::string& name) const;  // empty when absent
};

// `source` names the text in errors: malformed quoting throws common::ParseError
// ("runs.csv:3:17: ...").
CsvTable ParseCsv(const std::string& text, const std::string& source = "");
// Throws std::runtime_error naming the path when it cannot be read.
CsvTable ReadCsvFile(const std::filesystem::path& path);
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace recap::reports
