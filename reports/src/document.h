// The report's content before it is written: sections of paragraphs, figures, tables and
// raw HTML (the player), and the context that writes figure and table files as they are
// added. Internal to recap::reports.
#pragma once

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "recap/reports/report.h"
#include "recap/reports/table.h"

namespace recap::reports::internal {

struct Figure {
  std::string name;     // figures/<name>.svg ...
  std::string title;    // "Figure 9: time histories"
  std::string caption;  // one paragraph
  std::string svg;      // inline-ready SVG (prolog, namespaces stripped; ids prefixed)
};

struct Block {
  enum class Kind { kParagraph, kFigure, kTable, kHtml };
  Kind kind = Kind::kParagraph;
  std::string text;      // paragraph text (plain; `code` spans allowed), or raw HTML
  std::string markdown;  // for kHtml: what report.md shows instead
  Figure figure;
  std::optional<Table> table;

  static Block Of(Kind kind, std::string text = "") {
    Block b;
    b.kind = kind;
    b.text = std::move(text);
    return b;
  }
  static Block OfTable(const Table& t) {
    Block b = Of(Kind::kTable);
    b.table = t;
    return b;
  }
};

struct Section {
  std::string id, title;
  std::vector<Block> blocks;
  void Paragraph(std::string text) {
    blocks.push_back(Block::Of(Block::Kind::kParagraph, std::move(text)));
  }
};

// A quantity a table shows from a result file: its column or key there, its label, unit and
// decimals, and its LaTeX label ("" for the label as it is).
struct Quantity {
  const char* key;
  const char* label;
  const char* unit;
  int decimals;
  const char* latex;
};

// The one-column versions of a figure (PDF and LaTeX): width and height [in], font [pt].
struct PaperSize {
  double width_in = 3.5, height_in = 2.6, font_pt = 7;
};

// gnuplot source of a single-quoted string ('it''s').
std::string GnuplotString(const std::string& s);
// gnuplot source of a label in two forms: `plain` (gnuplot's enhanced text, UTF-8: 't_c [s]',
// 'θ_0') for SVG, PNG and PDF, `latex` ('$t_c$ [s]', '$\theta_0$') for the LaTeX version.
// Figure scripts define L(plain, latex) (AddFigure).
std::string L(const std::string& plain, const std::string& latex);
// gnuplot code that runs `latex_code` for the LaTeX version and `plain_code` otherwise.
std::string IfTex(const std::string& latex_code, const std::string& plain_code);

// Writes figure and table files into the staging folder as they are added.
class ReportContext {
 public:
  ReportContext(std::filesystem::path root, const ReportOptions& options, ReportSummary* summary);

  // Writes figures/<name>.dat and .gp, runs gnuplot (SVG and PNG for screens, PDF and
  // LaTeX (latex/<name>.tex + .pdf) of one column at `paper`) and returns the figure with
  // its SVG inlined. `plot` is gnuplot code that draws the figure (it may use multiplot); the
  // script wraps it in a loop over the four terminals, with `datafile` set to the data,
  // `tex` true for the LaTeX version and `paper` for both one-column ones. Labels in `plot`
  // use L(...) where their LaTeX form differs.
  Figure AddFigure(const std::string& name, const std::string& title, const std::string& caption,
                   const std::string& data, const std::string& plot, PaperSize paper = {});
  // Writes tables/<name>.csv, .md, .tex.
  void AddTable(const Table& table);

  const ReportOptions& options() const { return options_; }
  const std::filesystem::path& root() const { return root_; }
  std::vector<std::string>& notes() { return summary_->notes; }
  // A unique prefix for names when the report has several inputs ("" for one).
  std::string prefix;

 private:
  std::filesystem::path root_;
  const ReportOptions& options_;
  ReportSummary* summary_;
  int figure_count_ = 0;
};

// Writes a table's files (ReportContext::AddTable) and adds it to the section.
inline void AddTableBlock(Section& sec, ReportContext& ctx, const Table& t) {
  ctx.AddTable(t);
  sec.blocks.push_back(Block::OfTable(t));
}

// Adds a figure (made by ReportContext::AddFigure) to the section.
inline void AddFigureBlock(Section& sec, Figure f) {
  Block b = Block::Of(Block::Kind::kFigure);
  b.figure = std::move(f);
  sec.blocks.push_back(std::move(b));
}

// j[key] as a number; NAN when j is not an object, or the key is missing or not a number.
inline double JsonNumber(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}

// Makes gnuplot's standalone SVG fit inside the page: drops the XML prolog and DOCTYPE,
// declares the SVG and XLink namespaces once on the root <svg> (the page is polyglot
// HTML/XHTML: an XML parser needs them, an HTML parser accepts them) and prefixes every id
// so several figures can share one page.
std::string InlineSvg(const std::string& svg, const std::string& id_prefix);

// One section per input kind.
Section SimulateSection(const std::filesystem::path& folder, ReportContext& ctx);
Section TuneSection(const std::filesystem::path& folder, ReportContext& ctx);
Section EstimateSection(const std::filesystem::path& folder, ReportContext& ctx);
Section MonteCarloSection(const std::filesystem::path& folder, ReportContext& ctx);

std::string RenderHtml(const std::string& title, const std::string& subtitle,
                       const std::vector<Section>& sections);
// report.tex: a LaTeX document with every paragraph, table (\input{tables/NAME.tex}) and
// figure (\input{figures/latex/NAME.tex}) in report order.
std::string RenderLatex(const std::string& title, const std::string& subtitle,
                        const std::vector<Section>& sections);
std::string RenderMarkdown(const std::string& title, const std::string& subtitle,
                           const std::vector<Section>& sections);

// "%.6g"-style number for data files (gnuplot reads it; shortest round trip).
std::string Num(double v);

}  // namespace recap::reports::internal
