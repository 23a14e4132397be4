// Tables of a report, written four ways from one description: CSV (for spreadsheets and
// pandas), Markdown (report.md, GitHub), LaTeX with booktabs rules (papers) and HTML.
//
//   Table t("impacts", "Impacts of the capture");
//   t.AddColumn("onset", "s");                    // header "onset [s]"
//   t.AddRow({Cell::Int(1), Cell::Number(3.2125, 3)});
//   WriteFile("tables/impacts.tex", t.ToLatex());
//
// A numeric cell keeps its value and the number of decimals shown: the CSV holds the full
// value (shortest round trip), the Markdown, LaTeX and HTML the rounded one, so a table in a
// paper and its CSV can be checked against each other. Very small or large values are shown
// in scientific notation. Text is escaped for each format.
//
// LaTeX (ToLatex): booktabs rules and siunitx (\usepackage{booktabs,siunitx}): every column
// holding numbers is an S column whose table-format fits its numbers (decimal points
// aligned), scientific values and text in it are braced ({\num{1.23e-12}}, {CAPTURED}), units
// are set with \si in a second header row ([\si{\degree\per\second}]). A column or a text
// cell can carry its own LaTeX source (math symbols: "capture time $t_c$", "$\theta_h$");
// straight quotes in escaped text become TeX quotes. A table of more than kMaxColumnsUpright
// columns is a sidewaystable (\usepackage{rotating}), so that it fits the page.
#pragma once

#include <string>
#include <vector>

namespace recap::reports {

struct Cell {
  enum class Kind { kText, kNumber, kMissing };
  Kind kind = Kind::kMissing;
  std::string text;
  double value = 0.0;
  int decimals = 3;      // fixed-point decimals, or significant digits - 1 when scientific
  bool scientific = false;

  std::string latex;     // LaTeX source of a text cell; "" : the escaped text

  static Cell Text(std::string s, std::string latex = "");
  static Cell Number(double v, int decimals);  // NaN gives a missing cell
  static Cell Scientific(double v, int digits_after_point);
  static Cell Int(long long v);
  static Cell Missing();
  // The rounded display string (plain ASCII, "-" for missing).
  std::string Display() const;
};

class Table {
 public:
  static constexpr size_t kMaxColumnsUpright = 7;

  // latex_caption: the caption's LaTeX source ("" : the escaped caption).
  Table(std::string name, std::string caption, std::string latex_caption = "")
      : name_(std::move(name)),
        caption_(std::move(caption)),
        latex_caption_(std::move(latex_caption)) {}
  // latex_header: the header's LaTeX source ("" : the escaped header).
  void AddColumn(std::string header, std::string unit = "", std::string latex_header = "");
  void AddRow(std::vector<Cell> row);  // throws std::logic_error on a size mismatch

  const std::string& name() const { return name_; }
  const std::string& caption() const { return caption_; }
  size_t NumRows() const { return rows_.size(); }
  size_t NumColumns() const { return headers_.size(); }
  const Cell& At(size_t row, size_t column) const { return rows_[row][column]; }
  std::string Header(size_t column) const;  // "name [unit]"
  // Right-aligned in Markdown and LaTeX: every cell a number or missing (never column 0).
  bool NumericColumn(size_t column) const;

  std::string ToCsv() const;
  std::string ToMarkdown() const;
  // A table (or sidewaystable) float with \caption, \label{tab:<name>}, booktabs, siunitx.
  std::string ToLatex() const;
  std::string ToHtml() const;

 private:
  std::string name_, caption_, latex_caption_;
  std::vector<std::string> headers_, units_, latex_headers_;
  std::vector<std::vector<Cell>> rows_;
};

std::string EscapeHtml(const std::string& s);
// Escapes LaTeX's special characters and turns straight quotes into TeX quotes ("a" ->
// ``a'', 'a' -> `a').
std::string EscapeLatex(const std::string& s);
// A unit as siunitx source: "deg/s" -> \si{\degree\per\second}, "N m" -> \si{\newton\metre};
// "" and "-" (dimensionless) -> ""; a unit it does not know is escaped text.
std::string LatexUnit(const std::string& unit);

}  // namespace recap::reports
