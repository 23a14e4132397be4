// Figures of a simulation: 8 (snapshots of chaser and target) and the multi-panel time
// histories of Figures 9, 10 and 14.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "recap/common/output.h"
#include "simulate_section.h"

namespace recap::reports::internal::simulate {

namespace {

// A tick spacing that gives about three labelled ticks over `span` (1, 2 or 5 times a power
// of ten): gnuplot's own choice ignores the panel's size, and in the small panels of a
// multiplot its labels run into each other.
double TickStep(double span) {
  if (!(span > 0.0) || !std::isfinite(span)) return 1.0;
  const double raw = span / 3.0, decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= raw * (1.0 - 1e-12)) return m * decade;
  }
  return 10.0 * decade;
}

}  // namespace

std::vector<double> SnapshotTimes(const std::vector<double>& requested, double end) {
  if (!requested.empty()) return requested;
  // t = 0, round steps (1, 2 or 5 times a power of ten) and the end: about six panels.
  const double raw = end / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(std::max(raw, 1e-6))));
  double step = p;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) {
      step = m * p;
      break;
    }
  }
  std::vector<double> times;
  for (double t = 0; t < end - 0.25 * step && times.size() < 5; t += step) times.push_back(t);
  times.push_back(end);
  return times;
}

Figure SnapshotFigure(ReportContext& ctx, const PoseReader& poses, const std::vector<double>& times,
                      double r_t, double r_e) {
  std::string data = "# Figure 8 data: per snapshot i (0-based) four gnuplot indices:\n"
                     "# 4i: outlines (base rectangle, arm 1 joints..tip, arm 2), x_m y_m\n"
                     "# 4i+1: target disc x_m y_m radius_m; 4i+2: tips x_m y_m radius_m\n"
                     "# 4i+3: target rotation mark x_m y_m dx_m dy_m\n";
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto grow = [&](const Eigen::Vector2d& p, double r) {
    x0 = std::min(x0, p.x() - r), x1 = std::max(x1, p.x() + r);
    y0 = std::min(y0, p.y() - r), y1 = std::max(y1, p.y() + r);
  };
  std::string titles, tex_titles;
  for (size_t i = 0; i < times.size(); ++i) {
    const Pose p = poses.At(poses.RowAt(times[i]));
    titles += fmt::format("{}\"t = {:.1f} s\"", i ? ", " : "", p.t);
    tex_titles += fmt::format("{}'$t = {:.1f}$\\,s'", i ? ", " : "", p.t);
    data += fmt::format("# snapshot {} at t = {} s\n", i, Num(p.t));
    for (int c = 0; c <= 4; ++c) {
      const auto& v = p.chaser.base_corners[c % 4];
      data += Num(v.x()) + " " + Num(v.y()) + "\n";
      grow(v, 0);
    }
    for (const auto& arm : p.chaser.arm_points) {
      data += "\n";
      for (const auto& v : arm) {
        data += Num(v.x()) + " " + Num(v.y()) + "\n";
        grow(v, 0);
      }
    }
    data += "\n\n" + Num(p.target.x()) + " " + Num(p.target.y()) + " " + Num(r_t) + "\n\n\n";
    grow(p.target, r_t);
    for (const auto& arm : p.chaser.arm_points) {
      data += Num(arm.back().x()) + " " + Num(arm.back().y()) + " " + Num(r_e) + "\n";
      grow(arm.back(), r_e);
    }
    data += fmt::format("\n\n{} {} {} {}\n\n\n", Num(p.target.x()), Num(p.target.y()),
                        Num(r_t * std::cos(p.target_angle)), Num(r_t * std::sin(p.target_angle)));
  }
  const double pad = 0.1;
  const double x_tick = TickStep(x1 - x0 + 2 * pad), y_tick = TickStep(y1 - y0 + 2 * pad);
  const int n = static_cast<int>(times.size());
  const int cols = n <= 3 ? n : (n <= 4 ? 2 : 3);
  const int rows = (n + cols - 1) / cols;
  const std::string plot = fmt::format(
      "  array T[{n}] = [{titles}]\n"
      "  if (tex) {{\n    array T[{n}] = [{tex_titles}]\n  }}\n"
      "  set multiplot layout {rows},{cols} title (paper ? '' : 'Snapshots of chaser and target')\n"
      "  set size ratio -1\n"
      "  set xrange [{x0}:{x1}]\n  set yrange [{y0}:{y1}]\n"
      "  set xlabel L('x [m]', '$x$ [m]')\n  set ylabel L('y [m]', '$y$ [m]')\n"
      "  set tics out nomirror\n"
      "  set xtics {xt}\n  set ytics {yt}\n"
      "  set style fill transparent solid 0.35 border\n"
      "  do for [i=0:{nm1}] {{\n"
      "    set title T[i+1]\n"
      "    plot datafile index 4*i+1 using 1:2:3 with circles lc rgb '#4c72b0' notitle, \\\n"
      "         datafile index 4*i using 1:2 with lines lw 2 lc rgb '#333333' notitle, \\\n"
      "         datafile index 4*i+2 using 1:2:3 with circles lc rgb '#c44e52' notitle, \\\n"
      "         datafile index 4*i+3 using 1:2:3:4 with vectors nohead lw 2 lc rgb '#1a2e5a' "
      "notitle\n"
      "  }}\n"
      "  unset multiplot",
      fmt::arg("n", n), fmt::arg("titles", titles), fmt::arg("tex_titles", tex_titles),
      fmt::arg("rows", rows),
      fmt::arg("cols", cols), fmt::arg("xt", Num(x_tick)), fmt::arg("yt", Num(y_tick)),
      fmt::arg("x0", Num(x0 - pad)), fmt::arg("x1", Num(x1 + pad)),
      fmt::arg("y0", Num(y0 - pad)), fmt::arg("y1", Num(y1 + pad)), fmt::arg("nm1", n - 1));
  return ctx.AddFigure(
      "fig8-snapshots", "Figure 8: snapshots of chaser and target",
      "The chaser's base (rectangle), links (segments between the joints, recomputed from the "
      "recorded base pose and joint angles) and tips (red), and the target disc (blue) with a "
      "radial mark that turns with it, at the times shown (the paper's Figure 8).",
      data, plot, PaperSize{3.5, 0.4 + 1.45 * rows, 7});
}

namespace {

// The LaTeX form of a short symbolic label: θ_0 -> $\theta_0$, v_x -> $v_x$; words without
// a symbol stay text ("chaser").
std::string SymbolLatex(const std::string& label) {
  static const std::pair<const char*, const char*> kGreek[] = {
      {"θ", "\\theta"}, {"ω", "\\omega"}, {"τ", "\\tau"}, {"φ", "\\phi"},
      {"ρ", "\\rho"},   {"σ", "\\sigma"}, {"μ", "\\mu"}};
  std::string out = label;
  bool math = label.find('_') != std::string::npos;
  for (const auto& [utf8, tex] : kGreek) {
    for (size_t p; (p = out.find(utf8)) != std::string::npos;) {
      out.replace(p, std::char_traits<char>::length(utf8), tex);
      math = true;
    }
  }
  return math ? "$" + out + "$" : out;
}

// An axis unit in LaTeX: [deg/s] -> [$^\circ$/s], [N m] -> [N\,m].
std::string UnitLatex(const std::string& unit) {
  // cairolatex reads a label that starts with '[' as \makebox options: "{}" stops that.
  std::string out = unit.rfind('[', 0) == 0 ? "{}" : "";
  for (size_t i = 0; i < unit.size(); ++i) {
    if (unit.compare(i, 3, "deg") == 0) {
      out += "$^\\circ$";
      i += 2;
    } else if (unit[i] == ' ') {
      out += "\\,";
    } else if (unit[i] == '%') {
      out += "\\%";
    } else {
      out += unit[i];
    }
  }
  return out;
}

}  // namespace

Figure TimeFigure(ReportContext& ctx, const CsvTable& ts, const std::string& name,
                  const std::string& title, const std::string& caption,
                  const std::vector<Panel>& panels, int rows, int cols,
                  const std::vector<double>& marks) {
  // Columns the time series lacks are left out (with their panel if it has none left).
  std::vector<Panel> present;
  for (const Panel& p : panels) {
    Panel q = p;
    q.series.clear();
    for (const Series& s : p.series) {
      if (ts.Has(s.column)) q.series.push_back(s);
    }
    if (!q.series.empty()) present.push_back(q);
  }
  std::vector<std::string> columns = {"t_s"};
  for (const Panel& p : present) {
    for (const Series& s : p.series) {
      if (std::find(columns.begin(), columns.end(), s.column) == columns.end()) {
        columns.push_back(s.column);
      }
    }
  }
  std::string data = "#";
  for (const auto& c : columns) data += " " + c;
  data += "\n";
  std::vector<int> idx;
  for (const auto& c : columns) idx.push_back(ts.Column(c));
  for (size_t r = 0; r < ts.rows.size(); ++r) {
    for (size_t c = 0; c < idx.size(); ++c) {
      if (c) data += ' ';
      data += Num(ts.Number(r, idx[c]));
    }
    data += "\n";
  }
  std::string plot = fmt::format(
      "  set multiplot layout {},{} title (paper ? '' : {})\n  set grid\n"
      "  if (paper) {{\n"
      "    set key inside top right samplen 1 spacing (tex ? 1.3 : 0.8)\n"
      "    set lmargin 9\n"

      "  }} else {{\n"
      "    set key outside right top vertical samplen 1.5\n"
      "  }}\n"
      "  set xlabel L('t [s]', '$t$ [s]')\n",
      rows, cols, GnuplotString(title.substr(title.find(':') + 2)));
  // Vertical marks (impact onsets) as light arrows drawn in graph coordinates.
  for (size_t i = 0; i < marks.size(); ++i) {
    plot += fmt::format(
        "  set arrow {} from {},graph 0 to {},graph 1 nohead lc rgb '#cccccc' dt 2\n", i + 1,
        Num(marks[i]), Num(marks[i]));
  }
  static const char* kColours[] = {"#4c72b0", "#c44e52", "#55a868", "#8172b2"};
  double t_end = 0.0;
  for (size_t r = 0; r < ts.rows.size(); ++r) t_end = std::max(t_end, ts.Number(r, idx[0]));
  plot += fmt::format("  set xrange [0:{}]\n  set xtics {}\n", Num(t_end), Num(TickStep(t_end)));
  for (const Panel& p : present) {
    double lo = INFINITY, hi = -INFINITY;
    for (const Series& s : p.series) {
      const int c = ts.Column(s.column);
      for (size_t r = 0; r < ts.rows.size(); ++r) {
        const double v = ts.Number(r, c);
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      }
    }
    plot += fmt::format(
        "  set title {}\n  set ylabel {} offset (tex ? -1 : 0),0\n  set ytics {}\n  plot ",
        GnuplotString(p.title), L(p.ylabel, UnitLatex(p.ylabel)), Num(TickStep(hi - lo)));
    for (size_t s = 0; s < p.series.size(); ++s) {
      const int col = static_cast<int>(
          std::find(columns.begin(), columns.end(), p.series[s].column) - columns.begin() + 1);
      plot += fmt::format("{}datafile using 1:{} with lines lw 1.5 lc rgb '{}' title {}",
                          s ? ", \\\n       " : "", col, kColours[s % 4],
                          L(p.series[s].label, SymbolLatex(p.series[s].label)));
    }
    plot += "\n";
  }
  plot += "  unset multiplot";
  return ctx.AddFigure(name, title, caption, data, plot,
                       PaperSize{3.5, 0.35 + 1.5 * rows, 7});
}

}  // namespace recap::reports::internal::simulate
