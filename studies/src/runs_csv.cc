// The rows of runs.csv (runner.h): the header, a row's text and back.
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/format.h"
#include "recap/planner/metrics.h"
#include "runner_internal.h"

namespace recap::studies {
namespace {

double ParseDouble(const std::string& field) {
  if (field.empty()) return NAN;  // a missing value
  double value = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), value);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) {
    throw std::runtime_error("'" + field + "' is not a number");
  }
  return value;
}

template <typename Int>
Int ParseInteger(const std::string& field) {
  Int value = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), value);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) {
    throw std::runtime_error("'" + field + "' is not an integer");
  }
  return value;
}

}  // namespace

const std::vector<std::string>& MetricColumns() {
  static const std::vector<std::string> columns = [] {
    std::vector<std::string> names;
    for (const planner::Metric& m : planner::RunMetrics()) names.push_back(m.name);
    return names;
  }();
  return columns;
}

size_t MetricIndex(const std::string& name) { return planner::MetricIndex(name); }

std::string CsvHeader(const Study& study) {
  std::string header = "sample,seed";
  for (const std::string& key : study.keys()) header += fmt::format(",{}", key);
  header += fmt::format(",{}", planner::metric::kOutcome);
  for (const std::string& column : MetricColumns()) header += fmt::format(",{}", column);
  header += fmt::format(",message,{}\n", planner::metric::kWallTime);
  return header;
}

std::string FormatRow(const RunRow& row) {
  std::string line = fmt::format("{},{}", row.sample, row.seed);
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "," + string here.
  auto field = [&line](const std::string& text) {
    line += ',';
    line += text;
  };
  for (double v : row.values) field(common::FormatNumber(v));
  field(row.outcome);
  // A metric that is not defined (t_c without capture) is an empty cell (metrics.h).
  for (double v : row.metrics) field(std::isfinite(v) ? common::FormatNumber(v) : std::string());
  field(common::CsvField(row.message));
  field(fmt::format("{:.6f}", row.wall_time));
  line += '\n';
  return line;
}

namespace internal {

std::vector<std::string> HeaderFields(const std::string& header) {
  return common::ReadCsv(header, "the header").front().fields;
}

RunRow ParseRowFields(const std::vector<std::string>& fields, size_t keys) {
  const size_t expected = 2 + keys + 1 + MetricColumns().size() + 2;
  if (fields.size() != expected) {
    throw std::runtime_error(
        fmt::format("has {} fields, the header {}", fields.size(), expected));
  }
  RunRow row;
  size_t i = 0;
  row.sample = ParseInteger<int64_t>(fields[i++]);
  row.seed = ParseInteger<uint64_t>(fields[i++]);
  for (size_t k = 0; k < keys; ++k) row.values.push_back(ParseDouble(fields[i++]));
  row.outcome = fields[i++];
  for (size_t m = 0; m < MetricColumns().size(); ++m)
    row.metrics.push_back(ParseDouble(fields[i++]));
  row.message = fields[i++];
  row.wall_time = ParseDouble(fields[i++]);
  return row;
}

}  // namespace internal

RunRow ParseRow(const std::string& line, size_t keys) {
  std::vector<common::CsvRecord> records;
  try {
    records = common::ReadCsv(line, "");
  } catch (const common::ParseError& e) {
    throw std::runtime_error(
        fmt::format("column {}: {}", e.diagnostic().column, e.diagnostic().message));
  }
  if (records.size() != 1) {
    throw std::runtime_error(fmt::format("holds {} records, not one", records.size()));
  }
  return internal::ParseRowFields(records.front().fields, keys);
}

}  // namespace recap::studies
