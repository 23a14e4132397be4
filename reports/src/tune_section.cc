// The section of a `recap tune` folder: the lead (mode, algorithm, evaluations, status), the
// before/after table of tune.json, the convergence of history.csv and, for a grid, the
// heat map of landscape.csv (the formats of tuning/tuning_io.h).
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "recap/tuning/tuning.h"
#include "recap/tuning/tuning_io.h"

#include "recap/planner/metrics.h"
#include "recap/reports/csv.h"
#include "study_sections.h"

namespace recap::reports::internal {

namespace fs = std::filesystem;
namespace metric = planner::metric;
namespace {

// tune.json's and history.csv's objective.
constexpr const char* kObjective = tuning::kObjectiveColumn;

// The tuning parameter columns of history.csv / landscape.csv (scenario keys): those between
// "index" and "objective_s".
std::vector<std::string> ParameterColumns(const CsvTable& t) {
  std::vector<std::string> out;
  const int a = t.Column("index"), b = t.Column(kObjective);
  if (a < 0 || b < 0) return out;
  for (int c = a + 1; c < b; ++c) out.push_back(t.header[c]);
  return out;
}

// The unit of a scenario key as the schema gives it ("" when it is none or not a key).
std::string KeyUnit(const std::string& key) {
  try {
    return tuning::UnitOf(key);
  } catch (const std::exception&) {
    return "";
  }
}

// A tuned key as a plot axis: the key and its unit, control.theta_h_deg [deg].
std::string ParameterAxisLabel(const std::string& key) {
  const std::string unit = KeyUnit(key);
  const std::string suffix = unit.empty() ? "" : " [" + unit + "]";
  return L(key + suffix, "\\texttt{" + EscapeLatex(key) + "}" +
                             (unit.empty() ? "" : " [" + LatexUnit(unit) + "]")) +
         " noenhanced";
}

// The objective of every evaluation on a log axis. Evaluations that did not capture carry a
// penalty above t_max that would squash the scale: they are marked at the top of the plot
// instead (off scale), and the line is the best captured objective so far.
Figure ConvergenceFigure(ReportContext& ctx, const CsvTable& h) {
  std::string data =
      "# index objective_s best_so_far_s capture_time_s captured best_captured_so_far_s\n";
  double best = INFINITY, best_captured = INFINITY, lo = INFINITY, hi = -INFINITY;
  const int ci = h.Column("index"), co = h.Column(kObjective), ct = h.Column(metric::kCaptureTime),
            cout = h.Column(metric::kOutcome);
  int penalties = 0;
  for (size_t r = 0; r < h.rows.size(); ++r) {
    const double obj = h.Number(r, co);
    const bool captured = std::isfinite(h.Number(r, ct)) && std::isfinite(obj) && obj > 0 &&
                          (cout < 0 || h.Text(r, cout) == "CAPTURED");
    if (std::isfinite(obj)) best = std::min(best, obj);
    if (captured) {
      best_captured = std::min(best_captured, obj);
      lo = std::min(lo, obj);
      hi = std::max(hi, obj);
    } else {
      ++penalties;
    }
    data += fmt::format("{} {} {} {} {} {}\n", Num(h.Number(r, ci)), Num(obj), Num(best),
                        Num(h.Number(r, ct)), captured ? 1 : 0, Num(best_captured));
  }
  std::string plot =
      "  set grid\n  set key top right\n  set offsets 0.5, 0.5, 0, 0\n"
      "  set xlabel 'evaluation'\n"
      "  set ylabel " +
      L("objective [s] (t_c when captured)", "objective [s] ($t_c$ when captured)") +
      "\n  set title 'Tuning: convergence'\n  set logscale y\n";
  if (std::isfinite(lo)) {
    // A decade-aligned log range around the captured objectives, with room for the marks.
    const double top = hi * 1.25, bottom = lo / 1.15;
    // Labelled ticks at 1, 2, 3, 5 times the powers of ten inside the range: a log axis over
    // less than a decade has no labelled decade otherwise.
    std::string tics;
    for (double decade = std::pow(10.0, std::floor(std::log10(bottom))); decade <= top * 1.12;
         decade *= 10) {
      for (double m : {1.0, 1.5, 2.0, 3.0, 5.0, 7.0}) {
        const double v = m * decade;
        if (v >= bottom && v <= top * 1.12)
          tics += fmt::format("{}{}", tics.empty() ? "" : ", ", Num(v));
      }
    }
    plot += fmt::format("  set yrange [{}:{}]\n  marks = {}\n", Num(bottom), Num(top * 1.12),
                        Num(top));
    if (!tics.empty()) plot += "  set ytics (" + tics + ")\n";
    plot +=
        "  plot datafile using 1:($5 == 1 ? $2 : NaN) with points pt 7 ps 0.6 lc rgb '#4c72b0' "
        "title 'captured', \\\n"
        "       datafile using 1:($5 == 1 ? NaN : marks) with points pt 2 ps 0.8 lc rgb '#c44e52' "
        "title " + L("not captured (penalty, off scale)", "not captured (penalty, off scale)") +
        ", \\\n"
        "       datafile using 1:6 with steps lw 2 lc rgb '#333333' title 'best so far'";
  } else {
    plot +=
        "  plot datafile using 1:2 with points pt 2 lc rgb '#c44e52' title 'not captured "
        "(penalty)'";
  }
  return ctx.AddFigure(
      "tune-convergence", "Tuning: convergence history",
      fmt::format("The objective of every evaluation in the order the optimiser made them "
                  "(history.csv), on a log axis, and the best so far. A captured run's objective "
                  "is its capture time t_c; the {} evaluations that did not capture carry a "
                  "penalty above t_max and are marked (x) at the top, off scale.",
                  penalties),
      data, plot);
}

// The range of a grid axis and half its smallest step between distinct values.
struct AxisExtent {
  double lo = 0, hi = 1, half_step = 0.5;
};
AxisExtent Extent(const CsvTable& t, int column) {
  std::set<double> values;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    if (std::isfinite(t.Number(r, column))) values.insert(t.Number(r, column));
  }
  AxisExtent e;
  if (values.empty()) return e;
  e.lo = *values.begin();
  e.hi = *values.rbegin();
  double step = INFINITY;
  for (auto it = values.begin(); std::next(it) != values.end(); ++it) {
    step = std::min(step, *std::next(it) - *it);
  }
  if (!std::isfinite(step)) step = e.lo != 0 ? std::fabs(e.lo) * 0.1 : 1.0;  // one value
  e.half_step = step / 2;
  return e;
}

Figure LandscapeFigure(ReportContext& ctx, const CsvTable& l, const std::string& ax,
                       const std::string& ay) {
  const int cx = l.Column(ax), cy = l.Column(ay), co = l.Column(kObjective),
            ct = l.Column(metric::kCaptureTime);
  // Rows grouped by the first axis, blank lines between groups (gnuplot's grid layout, for
  // users who restyle the figure with pm3d).
  std::map<double, std::vector<size_t>> groups;
  for (size_t r = 0; r < l.rows.size(); ++r) groups[l.Number(r, cx)].push_back(r);
  std::string data = "# " + ax + " " + ay + " objective_s capture_time_s\n";
  size_t best = 0;
  for (size_t r = 0; r < l.rows.size(); ++r) {
    if (l.Number(r, co) < l.Number(best, co)) best = r;
  }
  for (auto& [x, rows] : groups) {
    std::sort(rows.begin(), rows.end(),
              [&](size_t a, size_t b) { return l.Number(a, cy) < l.Number(b, cy); });
    for (size_t r : rows) {
      data += fmt::format("{} {} {} {}\n", Num(x), Num(l.Number(r, cy)), Num(l.Number(r, co)),
                          Num(l.Number(r, ct)));
    }
    data += "\n";
  }
  data += fmt::format("\n# best\n{} {} {}\n", Num(l.Number(best, cx)), Num(l.Number(best, cy)),
                      Num(l.Number(best, co)));
  // One rectangle per grid point, centred on it and as wide as the grid spacing (a pm3d
  // surface would draw the cells between the points instead, one fewer each way, coloured by
  // a corner). The spacing is the smallest step between distinct values of each axis.
  const AxisExtent ex = Extent(l, cx), ey = Extent(l, cy);
  const std::string plot = fmt::format(
      "  set palette rgb 33,13,10\n  set style fill solid 1.0 noborder\n"
      "  set xlabel {}\n  set ylabel {}\n  set cblabel 'objective [s]'\n"
      "  set title 'Tuning landscape (best point marked)'\n  set tics out\n  set key below\n"
      "  set xrange [{}:{}]\n  set yrange [{}:{}]\n"
      "  plot datafile index 0 using 1:2:({}):({}):3 with boxxyerror fc palette notitle, \\\n"
      "       datafile index 1 using 1:2 with points pt 6 ps 2.6 lw 3 lc rgb 'black' "
      "title 'best grid point', \\\n"
      "       datafile index 1 using 1:2 with points pt 6 ps 2.2 lw 1.5 lc rgb 'white' notitle",
      ParameterAxisLabel(ax), ParameterAxisLabel(ay), Num(ex.lo - ex.half_step),
      Num(ex.hi + ex.half_step),
      Num(ey.lo - ey.half_step), Num(ey.hi + ey.half_step), Num(ex.half_step), Num(ey.half_step));
  return ctx.AddFigure(
      "tune-landscape", "Tuning: objective landscape",
      fmt::format("The tuning objective (t_c when captured) over the grid of {} and {} "
                  "(landscape.csv), as a heat map; the circle marks the best grid point.",
                  ax, ay),
      data, plot);
}

// Before (tune.json "nominal": the scenario's own parameters) and after ("best") for an
// optimisation; only the best grid point for a landscape, which has no nominal run.
Table EvaluationTable(const nlohmann::json& tune, const std::string& name, bool landscape) {
  Table t(name, landscape ? "Tuning landscape: the best grid point (tune.json)"
                          : "Tuning: the scenario's own parameters (before) and the tuned "
                            "ones (after), from tune.json");
  t.AddColumn("quantity");
  t.AddColumn("unit");
  std::vector<std::pair<std::string, const nlohmann::json*>> cols;
  if (landscape) {
    if (tune.contains("best")) cols.push_back({"best grid point", &tune["best"]});
  } else {
    if (tune.contains("nominal")) cols.push_back({"before", &tune["nominal"]});
    if (tune.contains("best")) cols.push_back({"after", &tune["best"]});
  }
  for (const auto& c : cols) t.AddColumn(c.first);
  // Parameters (scenario keys) in the order of tune.json's options.bounds, the order of
  // --params, then any others.
  std::vector<std::string> params;
  if (tune.contains("options") && tune["options"].contains("bounds")) {
    for (auto it = tune["options"]["bounds"].begin(); it != tune["options"]["bounds"].end(); ++it)
      params.push_back(it.key());
  }
  for (const auto& c : cols) {
    const nlohmann::json& p = c.second->value("parameters", nlohmann::json::object());
    for (auto it = p.begin(); it != p.end(); ++it) {
      if (std::find(params.begin(), params.end(), it.key()) == params.end())
        params.push_back(it.key());
    }
  }
  for (const std::string& p : params) {
    bool present = false;
    for (const auto& c : cols)
      present = present || c.second->value("parameters", nlohmann::json::object()).contains(p);
    if (!present) continue;
    std::vector<Cell> row = {Cell::Text(p, "\\texttt{" + EscapeLatex(p) + "}"),
                             Cell::Text(KeyUnit(p), LatexUnit(KeyUnit(p)))};
    for (const auto& c : cols) {
      row.push_back(
          Cell::Number(JsonNumber(c.second->value("parameters", nlohmann::json::object()), p), 4));
    }
    t.AddRow(row);
  }
  static const Quantity kMetrics[] = {
      {metric::kCaptureTime, "capture time t_c", "s", 3, "capture time $t_c$"},
      {kObjective, "objective", "s", 3, ""},
      {tuning::kSurrogateColumn, "surrogate objective", "s", 3, ""},
      {metric::kPeakContactForce, "peak contact force", "N", 3, ""},
      {metric::kPeakJointTorque, "peak joint torque", "N m", 3, ""},
      {metric::kPeakBaseAttitude, "peak base attitude", "deg", 3, ""}};
  for (const Quantity& m : kMetrics) {
    bool any = false;
    for (const auto& c : cols) any = any || c.second->contains(m.key);
    if (!any) continue;  // the surrogate exists for Ipopt runs only
    std::vector<Cell> row = {Cell::Text(m.label, m.latex), Cell::Text(m.unit, LatexUnit(m.unit))};
    for (const auto& c : cols)
      row.push_back(Cell::Number(JsonNumber(*c.second, m.key), m.decimals));
    t.AddRow(row);
  }
  std::vector<Cell> row = {Cell::Text("outcome"), Cell::Text("")};
  for (const auto& c : cols) row.push_back(Cell::Text(c.second->value("outcome", "-")));
  t.AddRow(row);
  return t;
}

}  // namespace

Section TuneSection(const fs::path& folder, ReportContext& ctx) {
  const nlohmann::json tune = ReadJson(folder / "tune.json");
  Section sec;
  sec.id = ctx.prefix + "tuning";
  sec.title = "Tuning " + FolderName(folder);
  std::string lead = fmt::format("`recap tune` result ({} mode", tune.value("mode", "optimize"));
  if (tune.contains("algorithm")) lead += ", algorithm " + tune["algorithm"].get<std::string>();
  if (tune.contains("evaluations"))
    lead += fmt::format(", {} evaluations", tune["evaluations"].dump());
  if (tune.contains("points")) lead += fmt::format(", {} grid points", tune["points"].dump());
  if (tune.contains("status")) lead += ", status " + tune["status"].get<std::string>();
  if (std::isfinite(JsonNumber(tune, metric::kWallTime)))
    lead += fmt::format(", {:.1f} s", JsonNumber(tune, metric::kWallTime));
  sec.Paragraph(lead + ").");
  if (fs::is_regular_file(folder / "tuned.toml")) {
    sec.Paragraph("`tuned.toml` in the result folder is the scenario with the tuned values: `recap "
                  "simulate " + (folder / "tuned.toml").string() + "` replays the tuned point.");
  }
  if (tune.contains("warnings") && tune["warnings"].is_array()) {
    for (const auto& w : tune["warnings"]) {
      if (w.is_string()) sec.Paragraph("Warning: " + w.get<std::string>() + ".");
    }
  }
  const bool landscape = tune.value("mode", "") == "landscape";
  AddTableBlock(sec, ctx,
                EvaluationTable(tune, ctx.prefix + (landscape ? "tune-best" : "tune-before-after"),
                                landscape));
  if (fs::is_regular_file(folder / "history.csv")) {
    const CsvTable h = ReadCsvFile(folder / "history.csv");
    if (h.Has(kObjective) && !h.rows.empty()) AddFigureBlock(sec, ConvergenceFigure(ctx, h));
  }
  if (fs::is_regular_file(folder / "landscape.csv")) {
    const CsvTable l = ReadCsvFile(folder / "landscape.csv");
    std::vector<std::string> p = ParameterColumns(l);
    // θ_h x k_h when both were gridded, else the first two axes.
    const std::string theta_h = tuning::ParameterKey("theta_h"), k_h = tuning::ParameterKey("k_h");
    if (std::find(p.begin(), p.end(), theta_h) != p.end() &&
        std::find(p.begin(), p.end(), k_h) != p.end()) {
      p = {theta_h, k_h};
    }
    const std::vector<std::string> all = ParameterColumns(l);
    if (p.size() >= 2 && all.size() > 2) {
      p.resize(2);
      // More than two gridded parameters: the heat map is the slice through the best point.
      CsvTable slice = l;
      slice.rows.clear();
      size_t best = 0;
      const int co = l.Column(kObjective);
      for (size_t r = 0; r < l.rows.size(); ++r) {
        if (l.Number(r, co) < l.Number(best, co)) best = r;
      }
      std::string fixed;
      for (const std::string& a : all) {
        if (a == p[0] || a == p[1]) continue;
        fixed += fmt::format("{}{} = {}", fixed.empty() ? "" : ", ", a,
                             Num(l.Number(best, l.Column(a))));
      }
      for (size_t r = 0; r < l.rows.size(); ++r) {
        bool same = true;
        for (const std::string& a : all) {
          if (a != p[0] && a != p[1])
            same = same && l.Number(r, l.Column(a)) == l.Number(best, l.Column(a));
        }
        if (same) slice.rows.push_back(l.rows[r]);
      }
      sec.Paragraph(
          fmt::format("landscape.csv grids {} parameters: the heat map shows the slice "
                      "through its best point ({}).",
                      all.size(), fixed));
      if (slice.rows.size() >= 4) AddFigureBlock(sec, LandscapeFigure(ctx, slice, p[0], p[1]));
    } else if (p.size() >= 2 && l.rows.size() >= 4) {
      AddFigureBlock(sec, LandscapeFigure(ctx, l, p[0], p[1]));
    } else {
      sec.Paragraph("landscape.csv has fewer than two gridded parameters: no heat map.");
    }
  }
  return sec;
}

}  // namespace recap::reports::internal
