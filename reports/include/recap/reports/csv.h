// A small reader for the CSV files recap writes (a header row, then one record a line,
// comma-separated, no quoting: recap never writes commas inside a field).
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

CsvTable ParseCsv(const std::string& text);
// Throws std::runtime_error naming the path when it cannot be read.
CsvTable ReadCsvFile(const std::filesystem::path& path);
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace recap::reports
