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
// in scientific notation (LaTeX: $1.23\times10^{-12}$). Text is escaped for each format.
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

  static Cell Text(std::string s);
  static Cell Number(double v, int decimals);  // NaN gives a missing cell
  static Cell Scientific(double v, int digits_after_point);
  static Cell Int(long long v);
  static Cell Missing();
  // The rounded display string (plain ASCII, "-" for missing).
  std::string Display() const;
};

class Table {
 public:
  Table(std::string name, std::string caption) : name_(std::move(name)), caption_(std::move(caption)) {}
  void AddColumn(std::string header, std::string unit = "");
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
  std::string ToLatex() const;  // a table float with \caption, \label{tab:<name>}, booktabs
  std::string ToHtml() const;

 private:
  std::string name_, caption_;
  std::vector<std::string> headers_, units_;
  std::vector<std::vector<Cell>> rows_;
};

std::string EscapeHtml(const std::string& s);
std::string EscapeLatex(const std::string& s);

}  // namespace recap::reports
