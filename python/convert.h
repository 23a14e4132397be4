// Conversions between recap's results and Python objects, for the bindings in python/.
//
// Results reach Python through the same C++ code that writes the CLI's files, so that a
// dict or an array holds exactly what the file holds:
//   - JSON documents (summary.json, tune.json, estimate.json) as nlohmann::json, converted
//     to dicts, lists, floats, ints, str, bool and None (JsonToPython);
//   - CSV tables (timeseries.csv, events.csv, runs.csv, history.csv, residuals.csv) as the
//     text the CLI writes, parsed into one numpy array per column, keyed by the column's
//     name with its unit (ParseCsv off the GIL, then TableToPython). Every number in these
//     files is written in its shortest round-trip form, so parsing gives the same double
//     to the last bit.
#pragma once

#include <pybind11/pybind11.h>

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <variant>
#include <vector>

namespace recap::python {

namespace py = pybind11;

py::object JsonToPython(const nlohmann::json& j);

// One parsed CSV table. A column is int64 when it is named in `integer_columns` and every
// cell is an integer (uint64 when a value does not fit int64, e.g. runs.csv's seeds), bool
// when every cell is "true" or "false", float64 when every cell is a number, "nan" or empty
// (NaN), else str.
struct Table {
  using Column = std::variant<std::vector<double>, std::vector<int64_t>, std::vector<uint64_t>,
                              std::vector<bool>, std::vector<std::string>>;
  std::vector<std::string> names;
  std::vector<Column> columns;
};

// Needs no GIL. `csv`: a header record and rows, RFC 4180 (recap/common/csv.h: runs.csv's
// messages are quoted when they hold commas). Throws std::runtime_error for a row with the
// wrong number of cells, common::ParseError for malformed quoting.
Table ParseCsv(const std::string& csv, const std::vector<std::string>& integer_columns);

// A dict {column name: numpy array} in the file's column order.
py::dict TableToPython(Table&& table);  // moves the numeric columns into the arrays

}  // namespace recap::python
