#include "recap/reports/table.h"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

#include "recap/planner/output.h"

namespace recap::reports {

Cell Cell::Text(std::string s) {
  Cell c;
  c.kind = Kind::kText;
  c.text = std::move(s);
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

void Table::AddColumn(std::string header, std::string unit) {
  headers_.push_back(std::move(header));
  units_.push_back(std::move(unit));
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
        out += planner::FormatNumber(cell.value);
      } else if (cell.kind == Cell::Kind::kText) {
        std::string t = cell.text;
        for (char& ch : t) {
          if (ch == ',') ch = ';';
        }
        out += t;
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

std::string LatexCell(const Cell& cell) {
  if (cell.kind == Cell::Kind::kText) return EscapeLatex(cell.text);
  if (cell.kind == Cell::Kind::kMissing) return "--";
  if (cell.scientific) {
    const std::string s = cell.Display();  // d.dde[+-]xx
    const size_t e = s.find('e');
    const int exponent = std::stoi(s.substr(e + 1));
    return fmt::format("${}\\times10^{{{}}}$", s.substr(0, e), exponent);
  }
  const std::string s = cell.Display();
  return s[0] == '-' ? "$" + s + "$" : s;
}

}  // namespace

std::string Table::ToLatex() const {
  std::string spec;
  for (size_t c = 0; c < headers_.size(); ++c) spec += NumericColumn(c) ? 'r' : 'l';
  std::string out = "% recap report: table " + name_ + " (needs \\usepackage{booktabs})\n";
  out += "\\begin{table}[htbp]\n\\centering\n";
  out += "\\caption{" + EscapeLatex(caption_) + "}\n";
  out += "\\label{tab:" + name_ + "}\n";
  out += "\\begin{tabular}{" + spec + "}\n\\toprule\n";
  for (size_t c = 0; c < headers_.size(); ++c) {
    out += (c ? " & " : "") + EscapeLatex(headers_[c]);
    if (!units_[c].empty()) out += " [" + EscapeLatex(units_[c]) + "]";
  }
  out += " \\\\\n\\midrule\n";
  for (const auto& row : rows_) {
    for (size_t c = 0; c < row.size(); ++c) out += (c ? " & " : "") + LatexCell(row[c]);
    out += " \\\\\n";
  }
  out += "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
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
  for (char c : s) {
    switch (c) {
      case '_': case '%': case '&': case '#': case '$': case '{': case '}':
        out += '\\';
        out += c;
        break;
      case '\\': out += "\\textbackslash{}"; break;
      case '^': out += "\\^{}"; break;
      case '~': out += "\\~{}"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace recap::reports
