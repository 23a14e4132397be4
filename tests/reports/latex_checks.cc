// The checks of the LaTeX output (report_checks.h): report.tex through pdflatex, and a
// reader of the tables that checks their structure and parses their numbers back.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "check_text.h"
#include "report_checks.h"

namespace recap::reports::testing {
namespace {

namespace fs = std::filesystem;
using text::Context;
using text::IsSpace;
using text::Trim;

// Column count of a tabular spec such as "lrr", "|l|c|", "lp{3cm}r", "@{}lr@{}".
int SpecColumns(const std::string& spec, std::string* error) {
  int n = 0;
  for (size_t i = 0; i < spec.size(); ++i) {
    const char c = spec[i];
    auto skip_group = [&] {
      if (i + 1 < spec.size() && spec[i + 1] == '{') {
        const size_t close = spec.find('}', i + 1);
        i = close == std::string::npos ? spec.size() : close;
      }
    };
    if (c == 'l' || c == 'c' || c == 'r') {
      ++n;
    } else if (c == 'S') {  // siunitx, with an optional [options] group
      ++n;
      if (i + 1 < spec.size() && spec[i + 1] == '[') {
        const size_t close = spec.find(']', i + 1);
        i = close == std::string::npos ? spec.size() : close;
      }
    } else if (c == 'p' || c == 'm' || c == 'b') {
      ++n;
      skip_group();
    } else if (c == '@' || c == '!') {
      skip_group();
    } else if (c != '|' && !IsSpace(c)) {
      *error = "unknown column type '" + std::string(1, c) + "' in tabular spec {" + spec + "}";
      return -1;
    }
  }
  return n;
}

// Splits a row (without its trailing \\) at unescaped '&'.
std::vector<std::string> SplitCells(const std::string& row) {
  std::vector<std::string> cells;
  std::string cell;
  for (size_t i = 0; i < row.size(); ++i) {
    if (row[i] == '\\' && i + 1 < row.size()) {
      cell += row[i];
      cell += row[++i];
    } else if (row[i] == '&') {
      cells.push_back(Trim(cell));
      cell.clear();
    } else {
      cell += row[i];
    }
  }
  cells.push_back(Trim(cell));
  return cells;
}

}  // namespace

bool PdflatexAvailable() {
  int status = 0;
  RunCommand("pdflatex --version > /dev/null 2>&1", &status);
  return status == 0;
}

std::vector<std::string> PdflatexProblems(const fs::path& dir) {
  std::vector<std::string> problems;
  fs::remove(dir / "report.pdf");
  int status = 0;
  RunCommand("cd '" + dir.string() +
                 "' && pdflatex -interaction=nonstopmode -halt-on-error report.tex "
                 "> pdflatex.out 2>&1 < /dev/null",
             &status);
  const std::string log = ReadFile(dir / "report.log");
  std::istringstream lines(log);
  std::string error_lines, file = "report.tex";
  for (std::string line; std::getline(lines, line);) {
    // The file being read: the last "(./NAME" the log opened.
    for (size_t p = line.find("(./"); p != std::string::npos; p = line.find("(./", p + 1)) {
      const size_t end = line.find_first_of(" )\n", p + 1);
      file = line.substr(p + 3, end == std::string::npos ? std::string::npos : end - p - 3);
    }
    if (line.rfind("!", 0) == 0 || line.rfind("l.", 0) == 0) error_lines += line + "\n";
    if (line.find("Overfull \\hbox") != std::string::npos) {
      std::string next;
      std::getline(lines, next);
      problems.push_back("too wide (in " + file + "): " + line + ": " + next);
    }
    if (line.find("Missing character") != std::string::npos ||
        line.find("Undefined control sequence") != std::string::npos ||
        (line.find("LaTeX Warning: Reference") != std::string::npos &&
         line.find("undefined") != std::string::npos)) {
      problems.push_back(line);
    }
  }
  if (status != 0)
    problems.push_back("pdflatex failed (status " + std::to_string(status) + "): " + error_lines);
  if (!fs::is_regular_file(dir / "report.pdf")) problems.push_back("no report.pdf");
  return problems;
}

const std::vector<std::string>* LatexTable::Row(const std::string& label) const {
  for (const auto& r : rows) {
    if (!r.empty() && UnescapeLatex(r[0]) == label) return &r;
  }
  return nullptr;
}

int LatexTable::Column(const std::string& header_text) const {
  for (size_t c = 0; c < header.size(); ++c) {
    if (UnescapeLatex(header[c]) == header_text) return static_cast<int>(c);
  }
  return -1;
}

bool ParseLatexTable(const std::string& tex, LatexTable* table, std::string* error) {
  *table = LatexTable{};
  // Drop comments (an unescaped % to the end of the line).
  std::string src;
  {
    std::istringstream in(tex);
    std::string line;
    while (std::getline(in, line)) {
      for (size_t i = 0; i < line.size(); ++i) {
        if (line[i] == '\\' && i + 1 < line.size()) {
          ++i;
        } else if (line[i] == '%') {
          line.erase(i);
          break;
        }
      }
      src += line + "\n";
    }
  }
  // Braces balance (escaped ones aside).
  int depth = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    if (src[i] == '\\') {
      ++i;
    } else if (src[i] == '{') {
      ++depth;
    } else if (src[i] == '}' && --depth < 0) {
      *error = "a '}' without its '{' near: " + Context(src, i);
      return false;
    }
  }
  if (depth != 0) {
    *error = std::to_string(depth) + " unclosed '{'";
    return false;
  }
  // Environments: a stack of \begin{X} closed by \end{X} in order.
  std::vector<std::string> stack;
  size_t tabular_begin = std::string::npos, tabular_end = std::string::npos;
  int tabulars = 0;
  for (size_t p = 0; p < src.size(); ++p) {
    const bool begin = src.compare(p, 7, "\\begin{") == 0;
    const bool end = src.compare(p, 5, "\\end{") == 0;
    if (!begin && !end) continue;
    const size_t open = p + (begin ? 7 : 5);
    const size_t close = src.find('}', open);
    const std::string env = src.substr(open, close - open);
    if (begin) {
      stack.push_back(env);
      if (env == "tabular") {
        ++tabulars;
        const size_t spec_open = close + 1;
        if (spec_open >= src.size() || src[spec_open] != '{') {
          *error = "\\begin{tabular} without a column spec";
          return false;
        }
        size_t spec_close = spec_open + 1;
        for (int d = 1; spec_close < src.size(); ++spec_close) {
          if (src[spec_close] == '{') ++d;
          if (src[spec_close] == '}' && --d == 0) break;
        }
        table->spec = src.substr(spec_open + 1, spec_close - spec_open - 1);
        tabular_begin = spec_close + 1;
      }
    } else {
      if (stack.empty()) {
        *error = "\\end{" + env + "} without \\begin";
        return false;
      }
      if (stack.back() != env) {
        *error = "\\end{" + env + "} closes \\begin{" + stack.back() + "}";
        return false;
      }
      stack.pop_back();
      if (env == "tabular") tabular_end = p;
    }
    p = close;
  }
  if (!stack.empty()) {
    *error = "\\begin{" + stack.back() + "} is never closed";
    return false;
  }
  if (tabulars != 1 || tabular_begin == std::string::npos || tabular_end == std::string::npos) {
    *error = "expected exactly one tabular environment, found " + std::to_string(tabulars);
    return false;
  }
  const int columns = SpecColumns(table->spec, error);
  if (columns <= 0) {
    if (error->empty()) *error = "empty tabular spec";
    return false;
  }
  // The body: \toprule, header row(s), \midrule, rows, \bottomrule; one row a line.
  enum { kStart, kHeader, kBody, kDone } state = kStart;
  int header_rows = 0;
  std::istringstream body(src.substr(tabular_begin, tabular_end - tabular_begin));
  std::string line;
  while (std::getline(body, line)) {
    line = Trim(line);
    if (line.empty()) continue;
    if (line == "\\toprule") {
      if (state != kStart) {
        *error = "\\toprule not first";
        return false;
      }
      state = kHeader;
      continue;
    }
    if (line == "\\midrule") {
      if (state != kHeader || table->header.empty()) {
        *error = "\\midrule not after the header row";
        return false;
      }
      state = kBody;
      continue;
    }
    if (line == "\\bottomrule") {
      if (state != kBody) {
        *error = "\\bottomrule before \\midrule";
        return false;
      }
      state = kDone;
      continue;
    }
    if (state == kStart) {
      *error = "a row before \\toprule: " + line;
      return false;
    }
    if (state == kDone) {
      *error = "a row after \\bottomrule: " + line;
      return false;
    }
    if (line.size() < 2 || line.compare(line.size() - 2, 2, "\\\\") != 0) {
      *error = "a row that does not end with \\\\: " + line;
      return false;
    }
    std::vector<std::string> cells = SplitCells(line.substr(0, line.size() - 2));
    if (static_cast<int>(cells.size()) != columns) {
      *error = "a row of " + std::to_string(cells.size()) + " cells for the " +
               std::to_string(columns) + " columns of {" + table->spec + "}: " + line;
      return false;
    }
    if (state == kHeader) {
      // A second header row holds the units: each header cell is "name [unit]".
      if (table->header.size() >= 1 && header_rows >= 2) {
        *error = "more than two header rows";
        return false;
      }
      if (table->header.empty()) {
        table->header = std::move(cells);
      } else {
        for (size_t c = 0; c < cells.size(); ++c) {
          if (!cells[c].empty()) table->header[c] += " " + cells[c];
        }
      }
      ++header_rows;
    } else {
      table->rows.push_back(std::move(cells));
    }
  }
  if (state != kDone) {
    *error =
        state == kStart ? "no \\toprule" : (state == kHeader ? "no \\midrule" : "no \\bottomrule");
    return false;
  }
  return true;
}

namespace {

// The argument of a macro whose name ends at `p` (at its '{'), and the position after it.
std::string BracedArgument(const std::string& s, size_t p, size_t* after) {
  if (p >= s.size() || s[p] != '{') {
    *after = p;
    return "";
  }
  int depth = 0;
  for (size_t q = p; q < s.size(); ++q) {
    if (s[q] == '\\') {
      ++q;
    } else if (s[q] == '{') {
      ++depth;
    } else if (s[q] == '}' && --depth == 0) {
      *after = q + 1;
      return s.substr(p + 1, q - p - 1);
    }
  }
  *after = s.size();
  return s.substr(p + 1);
}

// \si{...} back to the units of the result files (the inverse of reports::LatexUnit).
std::string PlainUnit(const std::string& si) {
  static const std::pair<const char*, const char*> kUnits[] = {
      {"\\second", "s"}, {"\\metre", "m"}, {"\\newton", "N"}, {"\\newton\\metre", "N m"},
      {"\\newton\\second", "N s"}, {"\\newton\\metre\\second", "N m s"}, {"\\degree", "deg"},
      {"\\degree\\per\\second", "deg/s"}, {"\\metre\\per\\second", "m/s"}, {"\\radian", "rad"},
      {"\\radian\\per\\second", "rad/s"}, {"\\joule", "J"}, {"\\kilogram", "kg"},
      {"\\kilogram\\metre\\squared", "kg m^2"}, {"\\percent", "%"}, {"\\hertz", "Hz"},
      {"\\newton\\metre\\second\\per\\radian", "N m s/rad"},
      {"\\newton\\metre\\per\\radian", "N m/rad"}, {"\\newton\\per\\metre", "N/m"},
      {"\\newton\\second\\per\\metre", "N s/m"}};
  for (const auto& [a, b] : kUnits) {
    if (si == a) return b;
  }
  return "?" + si;
}

}  // namespace

std::string UnescapeLatex(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.compare(i, 16, "\\textbackslash{}") == 0) {
      out += '\\';
      i += 15;
    } else if ((s.compare(i, 4, "\\^{}") == 0) || (s.compare(i, 4, "\\~{}") == 0)) {
      out += s[i + 1];
      i += 3;
    } else if (s[i] == '\\' && i + 1 < s.size() &&
               std::string("_%&#${}").find(s[i + 1]) != std::string::npos) {
      out += s[++i];
    } else if (s[i] == '\\' && i + 1 < s.size() && s[i + 1] == ',') {
      out += ' ';
      ++i;
    } else if (s[i] == '\\' && i + 1 < s.size() &&
               std::isalpha(static_cast<unsigned char>(s[i + 1]))) {
      size_t e = i + 1;
      while (e < s.size() && std::isalpha(static_cast<unsigned char>(s[e]))) ++e;
      const std::string name = s.substr(i + 1, e - i - 1);
      if (name == "si") {
        size_t after = e;
        out += PlainUnit(BracedArgument(s, e, &after));
        i = after - 1;
      } else if (name == "textless" || name == "textgreater" || name == "textbar") {
        out += name == "textless" ? "<" : (name == "textgreater" ? ">" : "|");
        if (s.compare(e, 2, "{}") == 0) e += 2;
        i = e - 1;
      } else if (name == "mathrm" || name == "text" || name == "texttt" || name == "num" ||
                 name == "textit" || name == "emph") {
        i = e - 1;  // the braces of the argument are dropped below
      } else {
        out += name;  // \theta -> theta, \rho -> rho
        i = e - 1;
      }
    } else if (s.compare(i, 2, "``") == 0 || s.compare(i, 2, "''") == 0) {
      out += '"';
      ++i;
    } else if (s[i] == '`') {
      out += '\'';
    } else if (s[i] != '$' && s[i] != '{' && s[i] != '}') {
      out += s[i];
    }
  }
  return out;
}

double LatexNumber(const std::string& cell, double* tolerance) {
  *tolerance = NAN;
  std::string s = Trim(cell);
  // Braced (an S column's text or \num cell) and \num{...} as siunitx reads them.
  while (s.size() >= 2 && s.front() == '{' && s.back() == '}') s = Trim(s.substr(1, s.size() - 2));
  if (s.rfind("\\num{", 0) == 0 && s.back() == '}') s = s.substr(5, s.size() - 6);
  if (s.size() >= 2 && s.front() == '$' && s.back() == '$') s = s.substr(1, s.size() - 2);
  int exponent = 0;
  const size_t times = s.find("\\times10^{");
  const size_t e_pos = s.find_first_of("eE");
  if (times != std::string::npos) {
    const size_t close = s.find('}', times);
    if (close == std::string::npos || close + 1 != s.size()) return NAN;
    const std::string e = s.substr(times + 10, close - times - 10);
    char* end = nullptr;
    exponent = static_cast<int>(std::strtol(e.c_str(), &end, 10));
    if (e.empty() || *end != '\0') return NAN;
    s = s.substr(0, times);
  } else if (e_pos != std::string::npos) {
    const std::string e = s.substr(e_pos + 1);
    char* end = nullptr;
    exponent = static_cast<int>(std::strtol(e.c_str(), &end, 10));
    if (e.empty() || *end != '\0') return NAN;
    s = s.substr(0, e_pos);
  }
  if (s.empty()) return NAN;
  char* end = nullptr;
  const double m = std::strtod(s.c_str(), &end);
  if (*end != '\0' || !std::isfinite(m)) return NAN;
  const size_t dot = s.find('.');
  const int decimals = dot == std::string::npos ? 0 : static_cast<int>(s.size() - dot - 1);
  *tolerance = 0.5 * std::pow(10.0, exponent - decimals);
  return m * std::pow(10.0, exponent);
}

std::string CompareNumber(const std::string& what, const std::string& cell, double value) {
  double tol = 0;
  const double printed = LatexNumber(cell, &tol);
  if (Trim(cell) == "--" || Trim(cell) == "{--}") {
    return std::isfinite(value)
               ? what + ": the table shows no value, the result file has " + std::to_string(value)
               : "";
  }
  if (!std::isfinite(printed)) return what + ": '" + cell + "' is not a number";
  if (!std::isfinite(value)) return what + ": the table shows " + cell + ", the result has none";
  if (std::fabs(printed - value) <= tol * (1 + 1e-9) + 1e-12 * std::fabs(value)) return "";
  std::ostringstream m;
  m.precision(17);
  m << what << ": the table shows " << cell << ", the result file has " << value
    << " (allowed difference " << tol << ")";
  return m.str();
}

}  // namespace recap::reports::testing
