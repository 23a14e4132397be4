// The capture replayed: the HTML player (an inline SVG moved frame by frame by the page's
// script) and, for slides, an animated GIF drawn by gnuplot.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "recap/common/output.h"
#include "simulate_section.h"

namespace recap::reports::internal::simulate {

namespace fs = std::filesystem;

namespace {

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

}  // namespace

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
      fmt::arg("re", Num(r_e)),
      fmt::arg("last", std::max(1, std::min<int>(frames, ts.rows.size())) - 1),
      fmt::arg("frames", FramesJson(poses, ts, frames, end)));
  return h;
}

}  // namespace recap::reports::internal::simulate
