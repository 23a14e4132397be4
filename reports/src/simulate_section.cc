// The section of a `recap simulate` folder: summary and impact tables, the paper's Figures
// 8 (snapshots), 9 (time histories) and 10 (momentum), and the capture player.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "document.h"
#include "recap/common/output.h"
#include "recap/planner/metrics.h"
#include "recap/planner/scenario_io.h"
#include "recap/reports/csv.h"

namespace recap::reports::internal {
namespace {

namespace fs = std::filesystem;
namespace metric = planner::metric;
constexpr double kDegToRad = M_PI / 180.0;

double JsonNumber(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}

// The pose of chaser and target in one time-series row, in drawing terms.
struct Pose {
  double t = 0;
  ChaserDrawing chaser;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  double target_angle = 0;
  bool contact[2] = {false, false};
};

class PoseReader {
 public:
  PoseReader(const CsvTable& ts, const dynamics::Robot& robot) : ts_(ts), robot_(robot) {
    t_ = ts.Column("t_s");
    base_ = {ts.Column("base_x_m"), ts.Column("base_y_m"), ts.Column("base_attitude_deg")};
    target_ = {ts.Column("target_x_m"), ts.Column("target_y_m"), ts.Column("target_attitude_deg")};
    contact_ = {ts.Column("contact_1"), ts.Column("contact_2")};
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      for (int j = 0; j < robot.NumLinks(k); ++j) {
        joints_.push_back(ts.Column(fmt::format("joint_{}_{}_deg", k + 1, j + 1)));
      }
    }
  }
  // "" when every column the drawing needs is present, else the first missing one.
  std::string Missing() const {
    if (t_ < 0) return "t_s";
    for (int c : base_) if (c < 0) return "base_*";
    for (int c : target_) if (c < 0) return "target_*";
    for (int c : joints_) if (c < 0) return "joint_*_deg";
    return "";
  }
  Pose At(size_t row) const {
    Pose p;
    p.t = ts_.Number(row, t_);
    Eigen::VectorXd q(robot_.Dof());
    q(0) = ts_.Number(row, base_[0]);
    q(1) = ts_.Number(row, base_[1]);
    q(2) = ts_.Number(row, base_[2]) * kDegToRad;
    for (size_t i = 0; i < joints_.size(); ++i) q(3 + i) = ts_.Number(row, joints_[i]) * kDegToRad;
    p.chaser = DrawChaser(robot_, q);
    p.target = {ts_.Number(row, target_[0]), ts_.Number(row, target_[1])};
    p.target_angle = ts_.Number(row, target_[2]) * kDegToRad;
    for (int k = 0; k < 2; ++k) p.contact[k] = contact_[k] >= 0 && ts_.Number(row, contact_[k]) > 0.5;
    return p;
  }
  // The last row at or before time t (the first row for t before the start).
  size_t RowAt(double t) const {
    size_t best = 0;
    for (size_t r = 0; r < ts_.rows.size(); ++r) {
      if (ts_.Number(r, t_) <= t + 1e-9) best = r;
      else break;
    }
    return best;
  }

 private:
  const CsvTable& ts_;
  const dynamics::Robot& robot_;
  int t_;
  std::array<int, 3> base_, target_;
  std::array<int, 2> contact_;
  std::vector<int> joints_;
};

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

// A multi-panel time-history figure: each panel plots some columns against t_s.
struct Series {
  std::string column, label;  // label: gnuplot enhanced text (θ_0, v_x)
};
struct Panel {
  std::string title, ylabel;  // ylabel: a unit in brackets, [deg/s]
  std::vector<Series> series;
};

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
    plot += fmt::format("  set title {}\n  set ylabel {} offset (tex ? -1 : 0),0\n  set ytics {}\n  plot ",
                        GnuplotString(p.title), L(p.ylabel, UnitLatex(p.ylabel)),
                        Num(TickStep(hi - lo)));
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

std::string FramesJson(const PoseReader& poses, const CsvTable& ts, int frames, double end) {
  // Frame f shows the last time-series row at or before t_f = end f / (frames - 1).
  std::string out = "[";
  const int n = std::max(2, std::min<int>(frames, static_cast<int>(ts.rows.size())));
  size_t row = 0;
  const int t_col = ts.Column("t_s");
  auto r4 = [](double v) { return fmt::format("{:.4f}", v); };
  for (int f = 0; f < n; ++f) {
    const double t = end * f / (n - 1);
    while (row + 1 < ts.rows.size() && ts.Number(row + 1, t_col) <= t + 1e-9) ++row;
    const Pose p = poses.At(row);
    out += f ? ",\n[" : "\n[";
    out += fmt::format("{:.3f}", p.t);
    for (const auto& c : p.chaser.base_corners) out += fmt::format(",{},{}", r4(c.x()), r4(c.y()));
    for (const auto& arm : p.chaser.arm_points) {
      for (const auto& v : arm) out += fmt::format(",{},{}", r4(v.x()), r4(v.y()));
    }
    out += fmt::format(",{},{},{:.5f},{},{}]", r4(p.target.x()), r4(p.target.y()),
                       p.target_angle, p.contact[0] ? 1 : 0, p.contact[1] ? 1 : 0);
  }
  return out + "]";
}

// An animated GIF of the capture for slides (gnuplot's gif terminal): per frame the base,
// the arms, the tips (dark while in contact) and the target with its rotation mark, in a
// fixed frame that holds the whole run. Written to animation/, returns its file name.
std::string WriteGif(ReportContext& ctx, const PoseReader& poses, const CsvTable& ts,
                     double r_t, double r_e, int frames, double end) {
  const fs::path dir = ctx.root() / "animation";
  fs::create_directories(dir);
  const std::string name = ctx.prefix + "capture";
  const int n = std::max(2, std::min<int>(frames, static_cast<int>(ts.rows.size())));
  const int t_col = ts.Column("t_s");
  std::string data = "# recap report: the capture, per frame i (0-based) four gnuplot indices:\n"
                     "# 4i: outlines (base rectangle, arm 1 joints..tip, arm 2), x_m y_m\n"
                     "# 4i+1: target disc x_m y_m radius_m; 4i+2: tips x_m y_m radius_m "
                     "in_contact\n# 4i+3: target rotation mark x_m y_m dx_m dy_m\n";
  std::string times;
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto grow = [&](const Eigen::Vector2d& p, double r) {
    x0 = std::min(x0, p.x() - r), x1 = std::max(x1, p.x() + r);
    y0 = std::min(y0, p.y() - r), y1 = std::max(y1, p.y() + r);
  };
  size_t row = 0;
  for (int f = 0; f < n; ++f) {
    const double t = end * f / (n - 1);
    while (row + 1 < ts.rows.size() && ts.Number(row + 1, t_col) <= t + 1e-9) ++row;
    const Pose p = poses.At(row);
    times += fmt::format("{}{}", f ? ", " : "", Num(p.t));
    for (int c = 0; c <= 4; ++c) {
      const auto& v = p.chaser.base_corners[c % 4];
      data += fmt::format("{} {}\n", Num(v.x()), Num(v.y()));
      grow(v, 0);
    }
    for (const auto& arm : p.chaser.arm_points) {
      data += "\n";
      for (const auto& v : arm) {
        data += fmt::format("{} {}\n", Num(v.x()), Num(v.y()));
        grow(v, 0);
      }
    }
    data += fmt::format("\n\n{} {} {}\n\n\n", Num(p.target.x()), Num(p.target.y()), Num(r_t));
    grow(p.target, r_t);
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      const auto& tip = p.chaser.arm_points[k].back();
      data += fmt::format("{} {} {} {}\n", Num(tip.x()), Num(tip.y()), Num(r_e),
                          p.contact[k] ? 1 : 0);
      grow(tip, r_e);
    }
    data += fmt::format("\n\n{} {} {} {}\n\n\n", Num(p.target.x()), Num(p.target.y()),
                        Num(r_t * std::cos(p.target_angle)), Num(r_t * std::sin(p.target_angle)));
  }
  const double pad = 0.1;
  const std::string script = fmt::format(
      "# recap report: an animated GIF of the capture ({n} frames, 25 per second), for talks.\n"
      "# Rerun here (in animation/): gnuplot {name}.gp (writes {name}.gif from {name}.dat).\n"
      "datafile = '{name}.dat'\n"
      "array T[{n}] = [{times}]\n"
      "set terminal gif animate delay 4 loop 0 size 640,480 font 'sans,11' background 'white'\n"
      "set output '{name}.gif'\n"
      "set size ratio -1\nset xrange [{x0}:{x1}]\nset yrange [{y0}:{y1}]\n"
      "set xlabel 'x [m]'\nset ylabel 'y [m]'\nset tics out nomirror\n"
      "set style fill transparent solid 0.35 border\n"
      "do for [i=0:{nm1}] {{\n"
      "  set title sprintf('t = %.2f s', T[i+1])\n"
      "  plot datafile index 4*i+1 using 1:2:3 with circles lc rgb '#4c72b0' notitle, \\\n"
      "       datafile index 4*i using 1:2 with lines lw 3 lc rgb '#333333' notitle, \\\n"
      "       datafile index 4*i+2 using 1:2:3:($4 > 0 ? 0x6b1d20 : 0xc44e52) with circles "
      "lc rgb variable notitle, \\\n"
      "       datafile index 4*i+3 using 1:2:3:4 with vectors nohead lw 3 lc rgb '#1a2e5a' "
      "notitle\n"
      "}}\n"
      "unset output\n",
      fmt::arg("n", n), fmt::arg("name", name), fmt::arg("times", times),
      fmt::arg("x0", Num(x0 - pad)), fmt::arg("x1", Num(x1 + pad)), fmt::arg("y0", Num(y0 - pad)),
      fmt::arg("y1", Num(y1 + pad)), fmt::arg("nm1", n - 1));
  common::WriteFileAtomically(dir / (name + ".dat"), data);
  common::WriteFileAtomically(dir / (name + ".gp"), script);
  RunGnuplot(name + ".gp", dir, ctx.options().gnuplot);
  return name;
}

// The capture player: an inline SVG whose elements the page's script moves frame by frame.
std::string PlayerHtml(const std::string& id, const PoseReader& poses, const CsvTable& ts,
                       const dynamics::Robot& robot, double r_t, double r_e, int frames,
                       double end) {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  std::string trace;
  const int tx = ts.Column("target_x_m"), ty = ts.Column("target_y_m");
  for (size_t r = 0; r < ts.rows.size(); r += std::max<size_t>(1, ts.rows.size() / 400)) {
    const Pose p = poses.At(r);
    auto grow = [&](const Eigen::Vector2d& v, double rad) {
      x0 = std::min(x0, v.x() - rad), x1 = std::max(x1, v.x() + rad);
      y0 = std::min(y0, v.y() - rad), y1 = std::max(y1, v.y() + rad);
    };
    for (const auto& c : p.chaser.base_corners) grow(c, 0);
    for (const auto& arm : p.chaser.arm_points) grow(arm.back(), r_e);
    grow(p.target, r_t);
    trace += fmt::format("{:.4f},{:.4f} ", ts.Number(r, tx), -ts.Number(r, ty));
  }
  const double pad = 0.1;
  // y is flipped by negating it (SVG's y points down), in the script as here.
  std::string h = fmt::format(
      "<div class=\"player\" id=\"{id}\" data-links=\"{n0},{n1}\" data-frame=\"0\">\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"stage\" "
      "viewBox=\"{vx:.4f} {vy:.4f} {vw:.4f} {vh:.4f}\" role=\"img\" "
      "aria-label=\"Animation of the capture\">\n"
      "<polyline class=\"trace\" points=\"{trace}\" fill=\"none\" stroke=\"#9db4d9\" "
      "stroke-width=\"0.006\"/>\n"
      "<polygon class=\"base\" points=\"\" fill=\"#dddddd\" stroke=\"#333333\" "
      "stroke-width=\"0.012\"/>\n"
      "<polyline class=\"arm1\" points=\"\" fill=\"none\" stroke=\"#333333\" "
      "stroke-width=\"0.02\" stroke-linejoin=\"round\"/>\n"
      "<polyline class=\"arm2\" points=\"\" fill=\"none\" stroke=\"#333333\" "
      "stroke-width=\"0.02\" stroke-linejoin=\"round\"/>\n"
      "<circle class=\"target\" r=\"{rt}\" fill=\"#4c72b0\" fill-opacity=\"0.35\" "
      "stroke=\"#1a2e5a\" stroke-width=\"0.01\"/>\n"
      "<line class=\"mark\" stroke=\"#1a2e5a\" stroke-width=\"0.015\"/>\n"
      "<circle class=\"tip1\" r=\"{re}\" fill=\"#c44e52\" fill-opacity=\"0.8\"/>\n"
      "<circle class=\"tip2\" r=\"{re}\" fill=\"#c44e52\" fill-opacity=\"0.8\"/>\n"
      "</svg>\n"
      "<div class=\"controls\">\n"
      "<button type=\"button\" class=\"play\">Play</button>\n"
      "<button type=\"button\" class=\"step\">Next frame</button>\n"
      "<input type=\"range\" class=\"slider\" min=\"0\" max=\"{last}\" value=\"0\" "
      "aria-label=\"Time\"/>\n"
      "<output class=\"label\">t = 0.00 s</output>\n"
      "</div>\n"
      "<script type=\"application/json\" class=\"frames\">{frames}</script>\n"
      "</div>\n",
      fmt::arg("id", id), fmt::arg("n0", robot.NumLinks(0)), fmt::arg("n1", robot.NumLinks(1)),
      fmt::arg("vx", x0 - pad), fmt::arg("vy", -(y1 + pad)), fmt::arg("vw", x1 - x0 + 2 * pad),
      fmt::arg("vh", y1 - y0 + 2 * pad), fmt::arg("trace", trace), fmt::arg("rt", Num(r_t)),
      fmt::arg("re", Num(r_e)), fmt::arg("last", std::max(1, std::min<int>(frames, ts.rows.size())) - 1),
      fmt::arg("frames", FramesJson(poses, ts, frames, end)));
  return h;
}

Table SummaryTable(const nlohmann::json& s, const std::string& name) {
  // Physics only: the run's wall time is bookkeeping (summary.json keeps it).
  Table t(name, "Outcome and metrics of the run (summary.json)",
          "Outcome and metrics of the run (\\texttt{summary.json})");
  t.AddColumn("quantity");
  t.AddColumn("value");
  t.AddColumn("unit");
  auto row = [&](const char* label, const char* latex, Cell value, const char* unit) {
    t.AddRow({Cell::Text(label, latex), value, Cell::Text(unit, LatexUnit(unit))});
  };
  row("outcome", "", Cell::Text(s.value("outcome", "?")), "");
  row("capture time t_c", "capture time $t_c$",
      Cell::Number(JsonNumber(s, metric::kCaptureTime), 3),
      "s");
  row("end time", "", Cell::Number(JsonNumber(s, metric::kEndTime), 3), "s");
  if (s.contains(metric::kImpactsArm1)) {
    row("impacts, arm 1", "", Cell::Int(s.value(metric::kImpactsArm1, 0)), "");
    row("impacts, arm 2", "", Cell::Int(s.value(metric::kImpactsArm2, 0)), "");
  }
  row("peak contact force", "",
      Cell::Number(JsonNumber(s, metric::kPeakContactForce), 3), "N");
  row("peak joint torque", "",
      Cell::Number(JsonNumber(s, metric::kPeakJointTorque), 3), "N m");
  row("peak base attitude", "",
      Cell::Number(JsonNumber(s, metric::kPeakBaseAttitude), 3), "deg");
  row("final target spin", "",
      Cell::Number(JsonNumber(s, metric::kFinalTargetSpin), 3), "deg/s");
  row("final relative speed", "", Cell::Number(JsonNumber(s, metric::kFinalRelativeSpeed), 5),
      "m/s");
  if (s.contains(metric::kMomentumDriftLinear)) {
    row("momentum drift, linear", "",
        Cell::Scientific(JsonNumber(s, metric::kMomentumDriftLinear), 2), "");
    row("momentum drift, angular", "",
        Cell::Scientific(JsonNumber(s, metric::kMomentumDriftAngular), 2), "");
  }
  row("energy dissipated", "", Cell::Number(JsonNumber(s, metric::kEnergyDissipated), 4), "J");
  return t;
}

Table ImpactTable(const CsvTable& ev, const std::string& name) {
  Table t(name,
          "Impacts: onset, release, peak force, impulses and the change of the target's "
          "spin and speed (events.csv)",
          "Impacts: onset and release, peak contact force $F_\\mathrm{max}$, normal and "
          "friction impulses $J_n$, $J_t$, the target's spin $\\omega_t$ before and after, and "
          "the change $\\Delta v$ of its speed (\\texttt{events.csv})");
  struct Col {
    const char* csv;
    const char* header;
    const char* unit;
    int decimals;
    const char* latex;
  };
  static const Col kCols[] = {
      {"impact", "impact", "", 0, "impact"},
      {"arm", "arm", "", 0, "arm"},
      {"onset_s", "onset", "s", 3, "onset"},
      {"release_s", "release", "s", 3, "release"},
      {"duration_s", "duration", "s", 3, "duration"},
      {"peak_force_N", "peak force", "N", 3, "$F_\\mathrm{max}$"},
      {"normal_impulse_Ns", "normal impulse", "N s", 4, "$J_n$"},
      {"friction_impulse_Ns", "friction impulse", "N s", 4, "$J_t$"},
      {"spin_before_deg_s", "spin before", "deg/s", 3, "$\\omega_t$ before"},
      {"spin_after_deg_s", "spin after", "deg/s", 3, "$\\omega_t$ after"},
      {"speed_change_m_s", "speed change", "m/s", 5, "$\\Delta v$"},
  };
  std::vector<int> idx;
  for (const Col& c : kCols) {
    if (ev.Has(c.csv)) {
      t.AddColumn(c.header, c.unit, c.latex);
      idx.push_back(ev.Column(c.csv));
    } else {
      idx.push_back(-1);
    }
  }
  for (size_t r = 0; r < ev.rows.size(); ++r) {
    std::vector<Cell> row;
    for (size_t c = 0; c < idx.size(); ++c) {
      if (idx[c] < 0) continue;
      const double v = ev.Number(r, idx[c]);
      row.push_back(kCols[c].decimals == 0 && std::isfinite(v)
                        ? Cell::Int(static_cast<long long>(std::llround(v)))
                        : Cell::Number(v, kCols[c].decimals));
    }
    t.AddRow(std::move(row));
  }
  return t;
}

}  // namespace

Section SimulateSection(const fs::path& folder, ReportContext& ctx) {
  const nlohmann::json summary = nlohmann::json::parse(ReadTextFile(folder / "summary.json"));
  const CsvTable ts = ReadCsvFile(folder / "timeseries.csv");
  const CsvTable ev = fs::is_regular_file(folder / "events.csv")
                          ? ReadCsvFile(folder / "events.csv")
                          : CsvTable{};
  std::string name = "simulation";
  if (summary.contains("scenario") && summary["scenario"].contains("scenario")) {
    name = summary["scenario"]["scenario"].value("name", name);
  }
  Section sec;
  sec.id = ctx.prefix + "simulation";
  sec.title = "Simulation " + name;

  const std::string outcome = summary.value("outcome", "?");
  const double t_c = JsonNumber(summary, metric::kCaptureTime);
  const double end = JsonNumber(summary, metric::kEndTime);
  std::string lead = fmt::format("Scenario `{}` ({} rows of timeseries.csv, {} impacts in "
                                 "events.csv): outcome {}",
                                 name, ts.rows.size(), ev.rows.size(), outcome);
  if (std::isfinite(t_c)) lead += fmt::format(" at t_c = {:.3f} s", t_c);
  if (summary.contains("impact_sequence") && summary["impact_sequence"].is_array() &&
      !summary["impact_sequence"].empty()) {
    std::string arms;
    for (const auto& arm : summary["impact_sequence"]) {
      if (!arms.empty()) arms += ',';
      arms += arm.dump();
    }
    lead += "; arms of the successive impacts: " + arms;
  }
  const std::string message = summary.value("message", "");
  if (!message.empty()) lead += " (" + message + ")";
  sec.Paragraph(lead + ".");

  Table st = SummaryTable(summary, ctx.prefix + "summary");
  ctx.AddTable(st);
  sec.blocks.push_back(Block::OfTable(st));

  if (ts.rows.size() < 2) {
    sec.Paragraph("The time series has fewer than two rows: no figure can be drawn.");
    ctx.notes().push_back(folder.string() + ": time series too short for figures");
    return sec;
  }

  // The robot, for the drawings: scenario.toml (summary.json's "scenario" is the same
  // content) through the scenario parser, so the geometry is the one that was simulated.
  std::optional<planner::Scenario> scenario;
  try {
    if (fs::is_regular_file(folder / "scenario.toml")) {
      scenario = planner::ScenarioDocument::FromFile((folder / "scenario.toml").string()).Build();
    }
  } catch (const std::exception& e) {
    ctx.notes().push_back(folder.string() + ": scenario.toml unusable for drawings: " + e.what());
  }
  std::vector<double> onsets;
  for (size_t r = 0; r < ev.rows.size(); ++r) onsets.push_back(ev.Number(r, ev.Column("onset_s")));
  const double t_end = std::isfinite(end) ? end : ts.Number(ts.rows.size() - 1, ts.Column("t_s"));

  if (scenario) {
    const dynamics::Robot& robot = scenario->model.robot;
    const double r_t = scenario->model.target.radius;
    const double r_e = robot.arms[0].tip_radius;
    PoseReader poses(ts, robot);
    if (const std::string missing = poses.Missing(); !missing.empty()) {
      ctx.notes().push_back(folder.string() + ": timeseries.csv lacks " + missing +
                            ": no snapshots or animation");
    } else {
      Block fig = Block::Of(Block::Kind::kFigure);
      fig.figure = SnapshotFigure(ctx, poses, SnapshotTimes(ctx.options().snapshot_times, t_end),
                                  r_t, r_e);
      sec.blocks.push_back(fig);
      Block player = Block::Of(Block::Kind::kHtml);
      player.text = "<h3>Animation of the capture</h3>\n" +
                    PlayerHtml(ctx.prefix + "player", poses, ts, robot, r_t, r_e,
                               ctx.options().animation_frames, t_end) +
                    "<p class=\"note\">The capture replayed from timeseries.csv: Play/Pause, "
                    "Next frame or drag the slider. Tips turn dark while in contact.</p>\n";
      player.markdown =
          "The HTML report (report.html) has a player of the capture (play/pause and a time "
          "slider) made from the same time series.";
      if (ctx.options().gif_frames > 0) {
        const std::string gif = WriteGif(ctx, poses, ts, r_t, r_e, ctx.options().gif_frames, t_end);
        player.text += fmt::format(
            "<p class=\"files\">For slides: an animated GIF of the capture ({} frames, plays "
            "anywhere without a network): <a href=\"animation/{}.gif\">GIF</a><a "
            "href=\"animation/{}.gp\">gnuplot script</a><a href=\"animation/{}.dat\">data</a></p>\n",
            ctx.options().gif_frames, gif, gif, gif);
        player.markdown += fmt::format(" For slides: an animated GIF, `animation/{}.gif`.", gif);
      }
      sec.blocks.push_back(player);
    }
  } else {
    ctx.notes().push_back(folder.string() + ": no scenario.toml: no snapshots or animation");
  }

  Block f9 = Block::Of(Block::Kind::kFigure);
  f9.figure = TimeFigure(
      ctx, ts, "fig9-time-histories", "Figure 9: time histories",
      "Chaser base position and attitude, the target's linear and angular velocity, and the "
      "total force and torque the tips exert on the target (the paper's Figure 9). Dashed "
      "lines: impact onsets (events.csv).",
      {{"A: chaser position", "[m]", {{"base_x_m", "x_0"}, {"base_y_m", "y_0"}}},
       {"B: chaser attitude", "[deg]", {{"base_attitude_deg", "θ_0"}}},
       {"C: target velocity", "[m/s]", {{"target_vx_m_s", "v_x"}, {"target_vy_m_s", "v_y"}}},
       {"D: target angular velocity", "[deg/s]", {{"target_spin_deg_s", "ω_t"}}},
       {"E: force on the target", "[N]", {{"force_x_N", "F_x"}, {"force_y_N", "F_y"}}},
       {"F: torque on the target", "[N m]", {{"torque_Nm", "τ_t"}}}},
      3, 2, onsets);
  sec.blocks.push_back(f9);

  Block f10 = Block::Of(Block::Kind::kFigure);
  f10.figure = TimeFigure(
      ctx, ts, "fig10-momentum", "Figure 10: momentum",
      "Linear momentum (x, y) and angular momentum about the inertial origin of the chaser, "
      "the target and the whole system (the paper's Figure 10): the exchange between chaser "
      "and target at each impact, and a constant total.",
      {{"A: linear momentum x", "[N s]",
        {{"chaser_px_Ns", "chaser"}, {"target_px_Ns", "target"}, {"total_px_Ns", "total"}}},
       {"B: linear momentum y", "[N s]",
        {{"chaser_py_Ns", "chaser"}, {"target_py_Ns", "target"}, {"total_py_Ns", "total"}}},
       {"C: angular momentum", "[N m s]",
        {{"chaser_L_Nms", "chaser"}, {"target_L_Nms", "target"}, {"total_L_Nms", "total"}}}},
      3, 1, onsets);
  sec.blocks.push_back(f10);

  // The paper's Figure 14 (its test-bed experiment): the joint angles of each arm next to
  // the chaser's and the target's motion.
  std::array<Panel, dynamics::kNumArms> joints;
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    joints[k] = {fmt::format("{}: joint angles, arm {}", k == 0 ? "A" : "B", k + 1), "[deg]", {}};
    for (int j = 1; ts.Has(fmt::format("joint_{}_{}_deg", k + 1, j)); ++j) {
      joints[k].series.push_back(
          {fmt::format("joint_{}_{}_deg", k + 1, j), fmt::format("φ_{{{}{}}}", k + 1, j)});
    }
  }
  if (joints[0].series.empty() && joints[1].series.empty()) {
    ctx.notes().push_back(folder.string() + ": timeseries.csv has no joint_*_deg: no Figure 14");
  } else {
    Block f14 = Block::Of(Block::Kind::kFigure);
    f14.figure = TimeFigure(
        ctx, ts, "fig14-joints-and-motion", "Figure 14: joint angles and motion",
        "The joint angles of arm 1 and of arm 2, the chaser base's position and attitude, and "
        "the target's linear and angular velocity (the panels of the paper's Figure 14, its "
        "test-bed experiment). Dashed lines: impact onsets (events.csv).",
        {joints[0], joints[1],
         {"C: chaser position", "[m]", {{"base_x_m", "x_0"}, {"base_y_m", "y_0"}}},
         {"D: chaser attitude", "[deg]", {{"base_attitude_deg", "θ_0"}}},
         {"E: target velocity", "[m/s]", {{"target_vx_m_s", "v_x"}, {"target_vy_m_s", "v_y"}}},
         {"F: target angular velocity", "[deg/s]", {{"target_spin_deg_s", "ω_t"}}}},
        3, 2, onsets);
    sec.blocks.push_back(f14);
  }

  if (ev.rows.empty()) {
    sec.Paragraph("No impact happened (events.csv is empty).");
  } else {
    Table it = ImpactTable(ev, ctx.prefix + "impacts");
    ctx.AddTable(it);
    sec.blocks.push_back(Block::OfTable(it));
  }
  return sec;
}

}  // namespace recap::reports::internal
