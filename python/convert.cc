#include "convert.h"

#include <fmt/format.h>
#include <pybind11/numpy.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "recap/common/csv.h"

namespace recap::python {
namespace {

template <typename T>
bool ParseWhole(std::string_view cell, T* value) {
  const char* end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

bool ParseDouble(std::string_view cell, double* value) {
  if (cell.empty()) {
    *value = NAN;
    return true;
  }
  return ParseWhole(cell, value);
}

Table::Column TypedColumn(const std::vector<std::string_view>& cells, bool integer) {
  if (integer) {
    std::vector<int64_t> ints(cells.size());
    bool ok = true;
    for (size_t i = 0; i < cells.size() && ok; ++i) ok = ParseWhole(cells[i], &ints[i]);
    if (ok) return ints;
    std::vector<uint64_t> unsigned_ints(cells.size());
    ok = true;
    for (size_t i = 0; i < cells.size() && ok; ++i) ok = ParseWhole(cells[i], &unsigned_ints[i]);
    if (ok) return unsigned_ints;
  }
  const auto is_bool = [](std::string_view c) { return c == "true" || c == "false"; };
  if (!cells.empty() && std::all_of(cells.begin(), cells.end(), is_bool)) {
    std::vector<bool> flags(cells.size());
    for (size_t i = 0; i < cells.size(); ++i) flags[i] = cells[i] == "true";
    return flags;
  }
  std::vector<double> numbers(cells.size());
  bool ok = true;
  for (size_t i = 0; i < cells.size() && ok; ++i) ok = ParseDouble(cells[i], &numbers[i]);
  if (ok) return numbers;
  return std::vector<std::string>(cells.begin(), cells.end());
}

// The column's own elements, without a copy: the array keeps the vector alive.
template <typename T>
py::array_t<T> ToArray(std::vector<T>&& v) {
  auto owner = std::make_unique<std::vector<T>>(std::move(v));
  const auto size = static_cast<py::ssize_t>(owner->size());
  T* data = owner->data();
  py::capsule base(owner.get(), [](void* p) { delete static_cast<std::vector<T>*>(p); });
  owner.release();  // the capsule deletes it
  return py::array_t<T>(size, data, base);
}

// numpy.array(strings, dtype="str") of ASCII strings, written straight into the array's
// UCS-4 cells instead of through a Python str per cell. recap's tables hold ASCII only
// (phases, outcomes, messages); for anything else (None: a byte over 0x7F or a NUL) the
// caller keeps numpy's own conversion.
py::object AsciiArray(const std::vector<std::string>& v) {
  size_t width = 1;  // numpy's dtype "str" of no or only empty strings is <U1
  for (const std::string& s : v) {
    for (const char c : s) {
      if (static_cast<unsigned char>(c) >= 0x80 || c == '\0') return py::none();
    }
    width = std::max(width, s.size());
  }
  const std::vector<py::ssize_t> shape = {static_cast<py::ssize_t>(v.size())};
  py::array a(py::dtype("<U" + std::to_string(width)), shape);
  auto* cells = static_cast<uint32_t*>(a.mutable_data());
  std::fill_n(cells, v.size() * width, uint32_t{0});
  for (size_t i = 0; i < v.size(); ++i) {
    std::copy(v[i].begin(), v[i].end(), cells + i * width);
  }
  return a;
}

}  // namespace

py::object JsonToPython(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
    case nlohmann::json::value_t::discarded: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    case nlohmann::json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const nlohmann::json& item : j) list.append(JsonToPython(item));
      return list;
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (const auto& [key, value] : j.items()) dict[py::str(key)] = JsonToPython(value);
      return dict;
    }
    case nlohmann::json::value_t::binary: break;
  }
  throw std::runtime_error("recap: a JSON value of an unexpected type");
}

Table ParseCsv(const std::string& csv, const std::vector<std::string>& integer_columns) {
  Table table;
  std::vector<std::vector<std::string>> cells;
  bool header = true;
  common::ForEachCsvRecord(csv, "", {}, [&](const common::CsvRecord& r) {
    if (header) {
      table.names = r.fields;
      cells.resize(r.fields.size());
      header = false;
      return;
    }
    if (r.fields.size() != cells.size()) {
      throw std::runtime_error(fmt::format("recap: CSV line {} has {} cells, the header {}",
                                           r.line, r.fields.size(), cells.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) cells[c].push_back(r.fields[c]);
  });
  for (size_t c = 0; c < cells.size(); ++c) {
    const bool integer = std::find(integer_columns.begin(), integer_columns.end(),
                                   table.names[c]) != integer_columns.end();
    const std::vector<std::string_view> views(cells[c].begin(), cells[c].end());
    table.columns.push_back(TypedColumn(views, integer));
  }
  return table;
}

py::dict TableToPython(Table&& table) {
  py::dict dict;
  const py::module_ numpy = py::module_::import("numpy");
  for (size_t c = 0; c < table.names.size(); ++c) {
    py::object array = std::visit(
        [&numpy](auto& v) -> py::object {
          using T = typename std::decay_t<decltype(v)>::value_type;
          if constexpr (std::is_same_v<T, std::string>) {
            if (py::object a = AsciiArray(v); !a.is_none()) return a;
            py::list items;
            for (const std::string& s : v) items.append(py::str(s));
            return numpy.attr("array")(items, py::arg("dtype") = "str");
          } else if constexpr (std::is_same_v<T, bool>) {
            py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
            for (size_t i = 0; i < v.size(); ++i) a.mutable_data()[i] = v[i];
            return a;
          } else {
            return ToArray(std::move(v));  // the table is the caller's to give away
          }
        },
        table.columns[c]);
    dict[py::str(table.names[c])] = array;
  }
  return dict;
}

}  // namespace recap::python
