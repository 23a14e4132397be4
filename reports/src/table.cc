#include "recap/reports/table.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/format.h"

namespace recap::reports {

Cell Cell::Text(std::string s, std::string latex) {
  Cell c;
  c.kind = Kind::kText;
  c.text = std::move(s);
  c.latex = std::move(latex);
  return c;
}

Cell Cell::Number(double v, int decimals) {
  if (!std::isfinite(v)) return Missing();
  Cell c;
  c.kind = Kind::kNumber;
  c.value = v;
  c.decimals = decimals;
  // Fixed point would show a tiny drift as 0.000: switch to scientific notation where the
  // shown digits would lose the value.
  const double a = std::fabs(v);
  if (a != 0.0 && (a < std::pow(10.0, -decimals) || a >= 1e9)) {
    c.scientific = true;
    c.decimals = 2;
  }
  return c;
}

Cell Cell::Scientific(double v, int digits_after_point) {
  Cell c = Number(v, digits_after_point);
  if (c.kind == Kind::kNumber) {
    c.scientific = true;
    c.decimals = digits_after_point;
  }
  return c;
}

Cell Cell::Int(long long v) {
  Cell c;
  c.kind = Kind::kNumber;
  c.value = static_cast<double>(v);
  c.decimals = 0;
  return c;
}

Cell Cell::Missing() { return Cell{}; }

std::string Cell::Display() const {
  switch (kind) {
    case Kind::kText:
      return text;
    case Kind::kMissing:
      return "-";
    case Kind::kNumber:
      break;
  }
  if (scientific) return fmt::format("{:.{}e}", value, decimals);
  std::string s = fmt::format("{:.{}f}", value, decimals);
  if (s.rfind("-", 0) == 0 && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

void Table::AddColumn(std::string header, std::string unit, std::string latex_header) {
  headers_.push_back(std::move(header));
  units_.push_back(std::move(unit));
  latex_headers_.push_back(std::move(latex_header));
}

void Table::AddRow(std::vector<Cell> row) {
  if (row.size() != headers_.size()) {
    throw std::logic_error(fmt::format("table {}: row of {} cells for {} columns", name_,
                                       row.size(), headers_.size()));
  }
  rows_.push_back(std::move(row));
}

std::string Table::Header(size_t column) const {
  return units_[column].empty() ? headers_[column]
                                : headers_[column] + " [" + units_[column] + "]";
}

std::string Table::ToCsv() const {
  // CSV headers follow the result files' convention: the unit is part of the name.
  std::string out;
  for (size_t c = 0; c < headers_.size(); ++c) {
    if (c) out += ',';
    std::string h = headers_[c];
    for (char& ch : h) {
      if (ch == ' ' || ch == ',') ch = '_';
    }
    if (!units_[c].empty()) {
      std::string u = units_[c];
      for (char& ch : u) {
        if (ch == ' ' || ch == '/' || ch == ',') ch = '_';
      }
      h += "_" + u;
    }
    out += h;
  }
  out += '\n';
  for (const auto& row : rows_) {
    for (size_t c = 0; c < row.size(); ++c) {
      if (c) out += ',';
      const Cell& cell = row[c];
      if (cell.kind == Cell::Kind::kNumber) {
        out += common::FormatNumber(cell.value);
      } else if (cell.kind == Cell::Kind::kText) {
        out += common::CsvField(cell.text);  // quoted when it holds a comma
      }
    }
    out += '\n';
  }
  return out;
}

bool Table::NumericColumn(size_t column) const {
  if (column == 0) return false;
  for (const auto& row : rows_) {
    if (row[column].kind == Cell::Kind::kText) return false;
  }
  return true;
}

std::string Table::ToMarkdown() const {
  std::string out = "| ";
  for (size_t c = 0; c < headers_.size(); ++c) out += (c ? " | " : "") + Header(c);
  out += " |\n|";
  for (size_t c = 0; c < headers_.size(); ++c) {
    out += NumericColumn(c) ? " ---: |" : " --- |";
  }
  out += '\n';
  for (const auto& row : rows_) {
    out += "| ";
    for (size_t c = 0; c < row.size(); ++c) {
      std::string d = row[c].Display();
      std::string escaped;
      for (char ch : d) {
        if (ch == '|') escaped += '\\';
        escaped += ch;
      }
      out += (c ? " | " : "") + escaped;
    }
    out += " |\n";
  }
  return out;
}

namespace {

// The siunitx S column of numbers: digits before and after the point, and a sign, over the
// fixed-point numbers of the column.
struct NumberFormat {
  int integer = 1, decimals = 0;
  bool sign = false, any = false;
};

NumberFormat ColumnFormat(const std::vector<std::vector<Cell>>& rows, size_t column) {
  NumberFormat f;
  for (const auto& row : rows) {
    const Cell& cell = row[column];
    if (cell.kind != Cell::Kind::kNumber) continue;
    f.any = true;
    if (cell.scientific) continue;  // braced: set by \num, outside the alignment
    std::string d = cell.Display();
    if (d[0] == '-') {
      f.sign = true;
      d.erase(0, 1);
    }
    const size_t dot = d.find('.');
    f.integer =
        std::max<int>(f.integer, static_cast<int>(dot == std::string::npos ? d.size() : dot));
    f.decimals = std::max(f.decimals, cell.decimals);
  }
  return f;
}

std::string LatexCell(const Cell& cell, bool s_column) {
  auto brace = [&](const std::string& t) { return s_column ? "{" + t + "}" : t; };
  if (cell.kind == Cell::Kind::kText) {
    return brace(cell.latex.empty() ? EscapeLatex(cell.text) : cell.latex);
  }
  if (cell.kind == Cell::Kind::kMissing) return brace("--");
  const std::string s = cell.Display();
  if (cell.scientific) return brace("\\num{" + s + "}");
  return s_column ? s : "\\num{" + s + "}";
}

}  // namespace

std::string Table::ToLatex() const {
  std::vector<bool> s_column(headers_.size(), false);
  std::string spec;
  bool any_unit = false;
  for (size_t c = 0; c < headers_.size(); ++c) {
    const NumberFormat f = ColumnFormat(rows_, c);
    s_column[c] = c > 0 && f.any;
    if (s_column[c]) {
      spec += fmt::format("S[table-format={}{}{}]", f.sign ? "-" : "", f.integer,
                          f.decimals > 0 ? fmt::format(".{}", f.decimals) : "");
    } else {
      spec += 'l';
    }
    any_unit = any_unit || !LatexUnit(units_[c]).empty();
  }
  const bool sideways = headers_.size() > kMaxColumnsUpright;
  const std::string env = sideways ? "sidewaystable" : "table";
  std::string out = "% recap report: table " + name_ + "\n";
  out += "% needs \\usepackage{booktabs,siunitx}" +
         std::string(sideways ? " and \\usepackage{rotating} (a sidewaystable: too wide for a "
                                "page upright)" : "") + "\n";
  out += "\\begin{" + env + "}" + (sideways ? "" : "[htbp]") + "\n\\centering\n";
  out += "\\caption{" + (latex_caption_.empty() ? EscapeLatex(caption_) : latex_caption_) + "}\n";
  out += "\\label{tab:" + name_ + "}\n";
  out += "\\begin{tabular}{" + spec + "}\n\\toprule\n";
  for (size_t c = 0; c < headers_.size(); ++c) {
    const std::string h = latex_headers_[c].empty() ? EscapeLatex(headers_[c]) : latex_headers_[c];
    out += (c ? " & " : "") + (s_column[c] ? "{" + h + "}" : h);
  }
  out += " \\\\\n";
  if (any_unit) {
    for (size_t c = 0; c < headers_.size(); ++c) {
      const std::string u = LatexUnit(units_[c]);
      // Braced: a row that starts with '[' would be read as the optional argument of \\.
      const std::string cell = u.empty() ? "" : "{[" + u + "]}";
      out += (c ? " & " : "") + cell;
    }
    out += " \\\\\n";
  }
  out += "\\midrule\n";
  for (const auto& row : rows_) {
    for (size_t c = 0; c < row.size(); ++c)
      out += (c ? " & " : "") + LatexCell(row[c], s_column[c]);
    out += " \\\\\n";
  }
  out += "\\bottomrule\n\\end{tabular}\n\\end{" + env + "}\n";
  return out;
}

std::string Table::ToHtml() const {
  std::string out = "<table class=\"data\" id=\"table-" + EscapeHtml(name_) + "\">\n<caption>" +
                    EscapeHtml(caption_) + "</caption>\n<thead><tr>";
  for (size_t c = 0; c < headers_.size(); ++c) out += "<th>" + EscapeHtml(Header(c)) + "</th>";
  out += "</tr></thead>\n<tbody>\n";
  for (const auto& row : rows_) {
    out += "<tr>";
    for (const Cell& cell : row) {
      out += cell.kind == Cell::Kind::kText ? "<td>" : "<td class=\"num\">";
      out += EscapeHtml(cell.Display()) + "</td>";
    }
    out += "</tr>\n";
  }
  out += "</tbody>\n</table>\n";
  return out;
}

std::string EscapeHtml(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string EscapeLatex(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    // A quote opens after the start, a space or an opening bracket; else it closes.
    const bool opening =
        i == 0 || s[i - 1] == ' ' || s[i - 1] == '(' || s[i - 1] == '[' || s[i - 1] == '\n';
    switch (c) {
      case '_': case '%': case '&': case '#': case '$': case '{': case '}':
        out += '\\';
        out += c;
        break;
      case '\\': out += "\\textbackslash{}"; break;
      case '^': out += "\\^{}"; break;
      case '~': out += "\\~{}"; break;
      case '"': out += opening ? "``" : "''"; break;
      case '\'': out += opening ? "`" : "'"; break;
      case '<': out += "\\textless{}"; break;
      case '>': out += "\\textgreater{}"; break;
      case '|': out += "\\textbar{}"; break;
      default: out += c;
    }
  }
  return out;
}

std::string LatexUnit(const std::string& unit) {
  static const std::pair<const char*, const char*> kUnits[] = {
      {"s", "\\second"},          {"m", "\\metre"},
      {"N", "\\newton"},          {"N m", "\\newton\\metre"},
      {"N s", "\\newton\\second"}, {"N m s", "\\newton\\metre\\second"},
      {"deg", "\\degree"},        {"deg/s", "\\degree\\per\\second"},
      {"m/s", "\\metre\\per\\second"}, {"rad", "\\radian"},
      {"rad/s", "\\radian\\per\\second"}, {"J", "\\joule"},
      {"kg", "\\kilogram"},       {"kg m^2", "\\kilogram\\metre\\squared"},
      {"%", "\\percent"},         {"Hz", "\\hertz"},
      {"N m s/rad", "\\newton\\metre\\second\\per\\radian"},
      {"N m/rad", "\\newton\\metre\\per\\radian"}, {"N/m", "\\newton\\per\\metre"},
      {"N s/m", "\\newton\\second\\per\\metre"},
  };
  if (unit.empty() || unit == "-") return "";
  for (const auto& [plain, si] : kUnits) {
    if (unit == plain) return std::string("\\si{") + si + "}";
  }
  return EscapeLatex(unit);
}

}  // namespace recap::reports
