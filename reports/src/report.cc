#include "recap/reports/report.h"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <set>
#include <stdexcept>

#include "document.h"
#include "recap/common/format.h"
#include "recap/common/output.h"
#include "recap/common/version.h"
#include "recap/dynamics/kinematics.h"
#include "recap/reports/csv.h"

namespace recap::reports {

namespace fs = std::filesystem;

const char* ToString(ResultKind kind) {
  switch (kind) {
    case ResultKind::kSimulate: return "simulate";
    case ResultKind::kTune: return "tune";
    case ResultKind::kEstimate: return "estimate";
    case ResultKind::kMonteCarlo: return "montecarlo";
    case ResultKind::kUnknown: break;
  }
  return "unknown";
}

ResultKind DetectResultKind(const fs::path& folder) {
  auto has = [&](const char* name) { return fs::is_regular_file(folder / name); };
  // montecarlo also writes a summary.json: runs.csv decides first.
  if (has("runs.csv")) return ResultKind::kMonteCarlo;
  if (has("tune.json")) return ResultKind::kTune;
  if (has("estimate.json")) return ResultKind::kEstimate;
  if (has("timeseries.csv") && has("summary.json")) return ResultKind::kSimulate;
  return ResultKind::kUnknown;
}

std::string ReportOptions::Validate() const {
  if (inputs.empty()) return "no result folder given";
  if (out.empty()) return "no output folder given";
  if (animation_frames < 2 || animation_frames > 5000) {
    return fmt::format("animation frames {} outside [2, 5000]", animation_frames);
  }
  for (double t : snapshot_times) {
    if (!std::isfinite(t) || t < 0) return fmt::format("snapshot time {} is not >= 0", t);
  }
  if (snapshot_times.size() > 12) return "at most 12 snapshot times";
  if (gif_frames != 0 && (gif_frames < 2 || gif_frames > 2000)) {
    return fmt::format("GIF frames {} outside [2, 2000] (0: no GIF)", gif_frames);
  }
  if (!(gnuplot.timeout_s > 0)) return "gnuplot timeout must be > 0";
  return "";
}

ChaserDrawing DrawChaser(const dynamics::Robot& robot, const Eigen::VectorXd& q) {
  dynamics::RobotData<double> data(robot);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(robot.Dof());
  dynamics::ForwardKinematics(robot, q, qd, data);
  ChaserDrawing d;
  const double c = std::cos(q(2)), s = std::sin(q(2));
  const double w = robot.base.size.x() / 2, h = robot.base.size.y() / 2;
  const std::array<Eigen::Vector2d, 4> local = {Eigen::Vector2d(-w, -h), Eigen::Vector2d(w, -h),
                                                Eigen::Vector2d(w, h), Eigen::Vector2d(-w, h)};
  for (int i = 0; i < 4; ++i) {
    d.base_corners[i] = data.base_position + Eigen::Vector2d(c * local[i].x() - s * local[i].y(),
                                                             s * local[i].x() + c * local[i].y());
  }
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    for (int j = 0; j <= robot.NumLinks(k); ++j)
      d.arm_points[k].push_back(data.joint_position[k][j]);
  }
  return d;
}

namespace internal {

std::string Num(double v) { return std::isfinite(v) ? common::FormatNumber(v) : "NaN"; }

ReportContext::ReportContext(fs::path root, const ReportOptions& options, ReportSummary* summary)
    : root_(std::move(root)), options_(options), summary_(summary) {
  fs::create_directories(root_ / "figures");
  fs::create_directories(root_ / "tables");
}

std::string GnuplotString(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += '\'';
    out += c;
  }
  return out + "'";
}

std::string L(const std::string& plain, const std::string& latex) {
  return "L(" + GnuplotString(plain) + ", " + GnuplotString(latex) + ")";
}

std::string IfTex(const std::string& latex_code, const std::string& plain_code) {
  return "  if (tex) {\n" + latex_code + "\n  } else {\n" + plain_code + "\n  }\n";
}

Figure ReportContext::AddFigure(const std::string& name, const std::string& title,
                                const std::string& caption, const std::string& data,
                                const std::string& plot, PaperSize paper) {
  const std::string full = prefix + name;
  const fs::path dir = root_ / "figures";
  const std::string size = fmt::format("{}in,{}in", Num(paper.width_in), Num(paper.height_in));
  std::string script = fmt::format(
      "# recap report: {title}\n"
      "# Restyle it and rerun here (in figures/): gnuplot {n}.gp. From {n}.dat it writes\n"
      "#   {n}.svg, {n}.png   800 x 600, for screens and the HTML report\n"
      "#   {n}.pdf            one column ({size}), vector (pdfcairo)\n"
      "#   latex/{n}.tex      the same for LaTeX (cairolatex, with latex/{n}.pdf): its text is\n"
      "#                      set by the document, in its fonts and math. In the paper:\n"
      "#                      \\graphicspath{{{{figures/latex/}}}} ... "
      "\\input{{figures/latex/{n}.tex}}\n"
      "# While `tex` is 1, L(plain, latex) gives each label its LaTeX form; `paper` is 1 for\n"
      "# both one-column versions (their caption carries the title). The LaTeX text is\n"
      "# \\footnotesize (cairolatex's header), its font size here only the spacing gnuplot plans "
      "for.\n"
      "L(plain, latex) = tex ? latex : plain\n"
      "do for [format in \"svg png pdf tex\"] {{\n"
      "  reset\n"
      "  tex = (format eq \"tex\")\n"
      "  paper = (format eq \"pdf\" || tex)\n"
      "  datafile = tex ? '../{n}.dat' : '{n}.dat'\n"
      "  if (format eq \"svg\") {{\n"
      "    set terminal svg size 800,600 dynamic font 'sans,12' background 'white'\n"
      "  }}\n"
      "  if (format eq \"png\") {{\n"
      "    set terminal pngcairo size 800,600 font 'sans,12' background 'white'\n"
      "  }}\n"
      "  if (format eq \"pdf\") {{\n"
      "    set terminal pdfcairo size {size} font 'sans,{font}' linewidth 0.7\n"
      "  }}\n"
      "  if (tex) {{\n"
      "    set terminal cairolatex pdf size {size} font ',{texfont}' linewidth 0.7 "
      "header '\\footnotesize'\n"
      "    cd 'latex'\n"
      "  }}\n"
      "  set output '{n}.'.(tex ? 'tex' : format)\n"
      "{plot}\n"
      "  unset output\n"
      "  if (tex) {{\n"
      "    cd '..'\n"
      "  }}\n"
      "}}\n",
      fmt::arg("title", title), fmt::arg("n", full), fmt::arg("size", size),
      fmt::arg("font", Num(paper.font_pt)), fmt::arg("texfont", Num(paper.font_pt + 1)),
      fmt::arg("plot", plot));
  fs::create_directories(dir / "latex");
  common::WriteFileAtomically(dir / (full + ".dat"), data);
  common::WriteFileAtomically(dir / (full + ".gp"), script);
  RunGnuplot(full + ".gp", dir, options_.gnuplot);
  Figure f;
  f.name = full;
  f.title = title;
  f.caption = caption;
  f.svg = InlineSvg(ReadTextFile(dir / (full + ".svg")), fmt::format("f{}_", ++figure_count_));
  summary_->figures.push_back(full);
  return f;
}

void ReportContext::AddTable(const Table& table) {
  const fs::path dir = root_ / "tables";
  const std::string base = table.name();
  common::WriteFileAtomically(dir / (base + ".csv"), table.ToCsv());
  common::WriteFileAtomically(dir / (base + ".md"), table.ToMarkdown());
  common::WriteFileAtomically(dir / (base + ".tex"), table.ToLatex());
  summary_->tables.push_back(base);
}

std::string InlineSvg(const std::string& svg, const std::string& id_prefix) {
  std::string s = svg;
  auto erase_between = [&](const std::string& open, const std::string& close) {
    for (size_t a; (a = s.find(open)) != std::string::npos;) {
      const size_t b = s.find(close, a);
      if (b == std::string::npos) break;
      s.erase(a, b + close.size() - a);
    }
  };
  erase_between("<?xml", "?>");
  erase_between("<!DOCTYPE", ">");
  for (const char* attr : {"xmlns:xlink=", "xmlns="}) {
    for (size_t a; (a = s.find(attr)) != std::string::npos;) {
      const size_t q = a + std::char_traits<char>::length(attr);
      const char quote = s[q];
      const size_t end = s.find(quote, q + 1);
      s.erase(a, end + 1 - a);
    }
  }
  auto replace_all = [&](const std::string& from, const std::string& to) {
    for (size_t a = 0; (a = s.find(from, a)) != std::string::npos; a += to.size()) {
      s.replace(a, from.size(), to);
    }
  };
  replace_all("id='", "id='" + id_prefix);
  replace_all("id=\"", "id=\"" + id_prefix);
  replace_all("href='#", "href='#" + id_prefix);
  replace_all("href=\"#", "href=\"#" + id_prefix);
  replace_all("url(#", "url(#" + id_prefix);
  const size_t start = s.find("<svg");
  if (start == std::string::npos) return s;
  // The namespace declarations, once, on the root: an HTML parser accepts them (it puts
  // <svg> in the SVG namespace by itself) and an XML parser needs them for xlink:href.
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" "
         "xmlns:xlink=\"http://www.w3.org/1999/xlink\"" +
         s.substr(start + 4);
}

}  // namespace internal

ReportSummary WriteReport(const ReportOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string e = options.Validate(); !e.empty()) throw std::invalid_argument(e);
  std::vector<ResultKind> kinds;
  for (const fs::path& in : options.inputs) {
    if (!fs::is_directory(in)) {
      throw std::invalid_argument(fmt::format("{}: not a result folder", in.string()));
    }
    const ResultKind kind = DetectResultKind(in);
    if (kind == ResultKind::kUnknown) {
      throw std::invalid_argument(fmt::format(
          "{}: not a recap result folder (expected timeseries.csv + summary.json from simulate, "
          "tune.json, estimate.json or runs.csv from montecarlo)",
          in.string()));
    }
    kinds.push_back(kind);
  }
  if (!GnuplotAvailable(options.gnuplot.program)) {
    // Fail before any work, with the same message RunGnuplot gives.
    RunGnuplot("none.gp", ".", options.gnuplot);
  }

  common::ResultDirectory out(options.out, options.force);
  ReportSummary summary;
  summary.directory = options.out;
  internal::ReportContext ctx(out.Path(""), options, &summary);
  std::vector<internal::Section> sections;
  std::set<std::string> used;
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    const fs::path& in = options.inputs[i];
    if (options.inputs.size() > 1) {
      std::string slug = fs::absolute(in).lexically_normal().filename().string();
      if (slug.empty())
        slug = fs::absolute(in).lexically_normal().parent_path().filename().string();
      for (char& c : slug) {
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') c = '-';
      }
      std::string unique = slug;
      for (int n = 2; used.count(unique); ++n) unique = fmt::format("{}-{}", slug, n);
      used.insert(unique);
      ctx.prefix = unique + "-";
    }
    switch (kinds[i]) {
      case ResultKind::kSimulate: sections.push_back(internal::SimulateSection(in, ctx)); break;
      case ResultKind::kTune: sections.push_back(internal::TuneSection(in, ctx)); break;
      case ResultKind::kEstimate: sections.push_back(internal::EstimateSection(in, ctx)); break;
      case ResultKind::kMonteCarlo: sections.push_back(internal::MonteCarloSection(in, ctx)); break;
      case ResultKind::kUnknown: break;
    }
  }
  std::string title = options.title;
  if (title.empty()) {
    title = "recap report";
    for (size_t i = 0; i < sections.size(); ++i) title += (i ? ", " : ": ") + sections[i].title;
  }
  std::string subtitle = "Generated by recap " + std::string(common::RecapVersion()) + " from ";
  for (size_t i = 0; i < options.inputs.size(); ++i) {
    subtitle += (i ? ", " : "") + std::string("`") + options.inputs[i].string() + "`";
  }
  subtitle += ".";
  common::WriteFileAtomically(out.Path("report.html"),
                               internal::RenderHtml(title, subtitle, sections));
  common::WriteFileAtomically(out.Path("report.md"),
                               internal::RenderMarkdown(title, subtitle, sections));
  common::WriteFileAtomically(out.Path("report.tex"),
                               internal::RenderLatex(title, subtitle, sections));
  out.Commit();
  summary.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace recap::reports
