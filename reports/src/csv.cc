#include "recap/reports/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "recap/common/csv.h"

namespace recap::reports {

int CsvTable::Column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

double CsvTable::Number(size_t row, int column) const {
  if (column < 0 || row >= rows.size() || column >= static_cast<int>(rows[row].size())) {
    return NAN;
  }
  const std::string& s = rows[row][column];
  if (s.empty()) return NAN;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) return NAN;
  return v;
}

const std::string& CsvTable::Text(size_t row, int column) const {
  static const std::string kEmpty;
  if (column < 0 || row >= rows.size() || column >= static_cast<int>(rows[row].size())) {
    return kEmpty;
  }
  return rows[row][column];
}

std::vector<double> CsvTable::NumberColumn(const std::string& name) const {
  const int c = Column(name);
  std::vector<double> out;
  if (c < 0) return out;
  out.reserve(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) out.push_back(Number(r, c));
  return out;
}

CsvTable ParseCsv(const std::string& text, const std::string& source) {
  CsvTable table;
  bool first = true;
  common::ForEachCsvRecord(text, source, {}, [&](const common::CsvRecord& r) {
    if (first) {
      table.header = r.fields;
      first = false;
    } else {
      table.rows.push_back(r.fields);
    }
  });
  return table;
}

std::string ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

CsvTable ReadCsvFile(const std::filesystem::path& path) {
  return ParseCsv(ReadTextFile(path), path.string());
}

}  // namespace recap::reports
