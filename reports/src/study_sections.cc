// The sections of `recap tune`, `recap estimate` and `recap montecarlo` folders. Each reads
// the files it finds (the formats are those of cli/tune_command.cc, estimation/estimate_io.h
// and studies/runner.h, summary.h) and shows what they hold; a missing file is a note.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "document.h"
#include "recap/planner/metrics.h"
#include "recap/reports/csv.h"
#include "recap/tuning/tuning.h"
#include "recap/tuning/tuning_io.h"

namespace recap::reports::internal {
namespace {

namespace fs = std::filesystem;
namespace metric = planner::metric;

// tune.json's and history.csv's objective.
constexpr const char* kObjective = tuning::kObjectiveColumn;

double JNum(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}

nlohmann::json ReadJson(const fs::path& p) { return nlohmann::json::parse(ReadTextFile(p)); }

// The folder's own name, also when it is given with a trailing slash ("results/tune/").
std::string FolderName(const fs::path& folder) {
  fs::path p = folder.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (p.filename().empty() || p.filename() == "." || p.filename() == "..") {
    p = fs::absolute(folder).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
  }
  return p.filename().string();
}

void AddTableBlock(Section& sec, ReportContext& ctx, const Table& t) {
  ctx.AddTable(t);
  sec.blocks.push_back(Block::OfTable(t));
}

void AddFigureBlock(Section& sec, Figure f) {
  Block b = Block::Of(Block::Kind::kFigure);
  b.figure = std::move(f);
  sec.blocks.push_back(std::move(b));
}

// The tuning parameter columns of history.csv / landscape.csv (scenario keys): those between
// "index" and "objective_s".
std::vector<std::string> ParameterColumns(const CsvTable& t) {
  std::vector<std::string> out;
  const int a = t.Column("index"), b = t.Column(kObjective);
  if (a < 0 || b < 0) return out;
  for (int c = a + 1; c < b; ++c) out.push_back(t.header[c]);
  return out;
}

// A sampled key as an axis label: as written (no enhanced text) and in \texttt for LaTeX.
std::string KeyLabel(const std::string& key) {
  return L(key, "\\texttt{" + EscapeLatex(key) + "}") + " noenhanced";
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
      "  set ylabel " + L("objective [s] (t_c when captured)", "objective [s] ($t_c$ when captured)") +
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
        if (v >= bottom && v <= top * 1.12) tics += fmt::format("{}{}", tics.empty() ? "" : ", ", Num(v));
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
        "  plot datafile using 1:2 with points pt 2 lc rgb '#c44e52' title 'not captured (penalty)'";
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
          Cell::Number(JNum(c.second->value("parameters", nlohmann::json::object()), p), 4));
    }
    t.AddRow(row);
  }
  struct Metric {
    const char* label;
    const char* key;
    const char* unit;
    int decimals;
    const char* latex;
  };
  static const Metric kMetrics[] = {
      {"capture time t_c", metric::kCaptureTime, "s", 3, "capture time $t_c$"},
      {"objective", kObjective, "s", 3, ""},
      {"surrogate objective", tuning::kSurrogateColumn, "s", 3, ""},
      {"peak contact force", metric::kPeakContactForce, "N", 3, ""},
      {"peak joint torque", metric::kPeakJointTorque, "N m", 3, ""},
      {"peak base attitude", metric::kPeakBaseAttitude, "deg", 3, ""}};
  for (const Metric& m : kMetrics) {
    bool any = false;
    for (const auto& c : cols) any = any || c.second->contains(m.key);
    if (!any) continue;  // the surrogate exists for Ipopt runs only
    std::vector<Cell> row = {Cell::Text(m.label, m.latex), Cell::Text(m.unit, LatexUnit(m.unit))};
    for (const auto& c : cols) row.push_back(Cell::Number(JNum(*c.second, m.key), m.decimals));
    t.AddRow(row);
  }
  std::vector<Cell> row = {Cell::Text("outcome"), Cell::Text("")};
  for (const auto& c : cols) row.push_back(Cell::Text(c.second->value("outcome", "-")));
  t.AddRow(row);
  return t;
}

// A distribution as the study file writes it (dist = "uniform", min = 6, max = 40), compact
// for a LaTeX table: uniform, min 6, max 40.
std::string DistributionLatex(const std::string& toml) {
  std::string out;
  std::stringstream in(toml);
  for (std::string part; std::getline(in, part, ',');) {
    const size_t eq = part.find('=');
    std::string key = part.substr(0, eq), value = eq == std::string::npos ? "" : part.substr(eq + 1);
    auto trim = [](std::string& x) {
      while (!x.empty() && (x.front() == ' ' || x.front() == '"')) x.erase(0, 1);
      while (!x.empty() && (x.back() == ' ' || x.back() == '"')) x.pop_back();
    };
    trim(key);
    trim(value);
    if (eq == std::string::npos) {  // a list continued ([1, 2, 3])
      out += ", " + EscapeLatex(key);
    } else if (key == "dist") {
      out += (out.empty() ? "" : ", ") + EscapeLatex(value);
    } else {
      out += (out.empty() ? "" : ", ") + EscapeLatex(key) + " " + EscapeLatex(value);
    }
  }
  return out;
}

// The sampled keys of runs.csv: the columns between "seed" and "outcome".
std::vector<std::string> SampledKeys(const CsvTable& runs) {
  std::vector<std::string> keys;
  const int a = runs.Column("seed"), b = runs.Column("outcome");
  if (a < 0 || b < 0) return keys;
  for (int c = a + 1; c < b; ++c) keys.push_back(runs.header[c]);
  return keys;
}

// A key as part of a file name: control.theta_h_deg -> control-theta-h-deg.
std::string Slug(const std::string& key) {
  std::string s;
  for (char c : key) s += std::isalnum(static_cast<unsigned char>(c)) ? c : '-';
  return s;
}

struct OutcomeStyle {
  const char* outcome;
  const char* colour;
  int point;
};
constexpr OutcomeStyle kOutcomeStyles[] = {{"CAPTURED", "#55a868", 7},
                                           {"ESCAPED", "#c44e52", 5},
                                           {"TIMEOUT", "#dd8452", 9},
                                           {"FAULT", "#8172b2", 13},
                                           {"INVALID", "#999999", 2}};

// Where in the sampled space the capture fails: every run at its values of two keys,
// coloured by outcome (one gnuplot index per outcome that occurs).
Figure SuccessMapFigure(ReportContext& ctx, const CsvTable& runs, const std::string& kx,
                        const std::string& ky) {
  const int cx = runs.Column(kx), cy = runs.Column(ky), co = runs.Column("outcome");
  std::string data = "# " + kx + " " + ky + " sample; one index per outcome, in the order:";
  std::string blocks, plot_items;
  int index = 0;
  for (const OutcomeStyle& o : kOutcomeStyles) {
    std::string block;
    int count = 0;
    for (size_t r = 0; r < runs.rows.size(); ++r) {
      if (runs.Text(r, co) != o.outcome) continue;
      const double x = runs.Number(r, cx), y = runs.Number(r, cy);
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      block += fmt::format("{} {} {}\n", Num(x), Num(y), runs.Text(r, runs.Column("sample")));
      ++count;
    }
    if (count == 0) continue;
    data += std::string(" ") + o.outcome;
    blocks += (index ? "\n\n" : "") + block;
    plot_items += fmt::format(
        "{}datafile index {} using 1:2 with points pt {} ps 0.7 lc rgb '{}' title '{} ({})'",
        index ? ", \\\n       " : "", index, o.point, o.colour, o.outcome, count);
    ++index;
  }
  data += "\n" + blocks;
  const std::string plot = fmt::format(
      "  set grid\n  set key outside top center horizontal samplen 1\n"
      "  set xlabel {}\n  set ylabel {}\n  set offsets graph 0.03, graph 0.03, graph 0.03, "
      "graph 0.03\n  set title (paper ? '' : 'Outcome of every run')\n  plot {}",
      KeyLabel(kx), KeyLabel(ky), plot_items.empty() ? "NaN notitle" : plot_items);
  return ctx.AddFigure("mc-map-" + Slug(kx) + "-vs-" + Slug(ky),
                       "Monte-Carlo: outcome over " + kx + " and " + ky,
                       "Every run of runs.csv at its sampled values of `" + kx + "` and `" + ky +
                           "`, coloured by outcome: where in the sampled space the capture "
                           "succeeds and where it fails.",
                       data, plot);
}

// t_c of the captured runs against each sampled key, one panel a key.
Figure CaptureTimeByKeyFigure(ReportContext& ctx, const CsvTable& runs,
                              const std::vector<std::string>& keys) {
  const int co = runs.Column(metric::kOutcome), ct = runs.Column(metric::kCaptureTime);
  std::string data = "# captured runs: capture_time_s sample, then one column per key:";
  for (const std::string& k : keys) data += " " + k;
  data += "\n";
  for (size_t r = 0; r < runs.rows.size(); ++r) {
    if (runs.Text(r, co) != "CAPTURED" || !std::isfinite(runs.Number(r, ct))) continue;
    data += fmt::format("{} {}", Num(runs.Number(r, ct)), runs.Text(r, runs.Column("sample")));
    for (const std::string& k : keys) data += fmt::format(" {}", Num(runs.Number(r, runs.Column(k))));
    data += "\n";
  }
  const int n = static_cast<int>(keys.size());
  const int cols = n == 1 ? 1 : 2, rows = (n + cols - 1) / cols;
  std::string plot = fmt::format(
      "  set multiplot layout {},{} title (paper ? '' : 'Capture time against each sampled key')\n"
      "  set grid\n  set ylabel {}\n  set offsets graph 0.03, graph 0.03, graph 0.05, graph 0.05\n",
      rows, cols, L("t_c [s]", "$t_c$ [s]"));
  for (int i = 0; i < n; ++i) {
    plot += fmt::format(
        "  set xlabel {}\n  plot datafile using {}:1 with points pt 7 ps 0.5 lc rgb '#4c72b0' "
        "notitle\n",
        KeyLabel(keys[i]), i + 3);
  }
  plot += "  unset multiplot";
  return ctx.AddFigure("mc-capture-time-by-key", "Monte-Carlo: capture time against each key",
                       "The capture time t_c of every captured run against each sampled key "
                       "(runs.csv): how each key moves t_c.",
                       data, plot, PaperSize{3.5, 0.35 + 1.6 * rows, 7});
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
  if (std::isfinite(JNum(tune, metric::kWallTime)))
    lead += fmt::format(", {:.1f} s", JNum(tune, metric::kWallTime));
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

Section EstimateSection(const fs::path& folder, ReportContext& ctx) {
  const nlohmann::json est = ReadJson(folder / "estimate.json");
  Section sec;
  sec.id = ctx.prefix + "estimation";
  sec.title = "Estimation " + FolderName(folder);
  std::string lead = "`recap estimate` result";
  if (est.contains("fit")) {
    const auto& f = est["fit"];
    lead +=
        fmt::format(": {} residuals, reduced chi-square {:.3f}, {}",
                    f.contains("residuals") ? f["residuals"].dump() : "?", JNum(f, "reduced_chi2"),
                    f.value("converged", false) ? "converged" : "not converged");
  }
  sec.Paragraph(lead + ".");
  Table t(ctx.prefix + "estimates", "Estimates with standard deviations against the truth");
  t.AddColumn("parameter");
  t.AddColumn("unit");
  t.AddColumn("estimate");
  t.AddColumn("sd");
  t.AddColumn("truth");
  t.AddColumn("error", "%");
  std::string data = "# k estimate/truth sd/truth  (parameters with a truth, in table order)\n";
  std::string names, tex_names;
  int k = 0;
  if (est.contains("parameters") && est["parameters"].is_object()) {
    const nlohmann::json& params = est["parameters"];
    // The estimator's order (estimate.json's correlation order: mass, inertia, friction, ...)
    // rather than the JSON object's alphabetical one; then any parameter it does not list.
    std::vector<std::string> order;
    if (est.contains("correlation") && est["correlation"].contains("order")) {
      for (const auto& n : est["correlation"]["order"]) {
        if (n.is_string() && params.contains(n.get<std::string>())) order.push_back(n);
      }
    }
    for (auto it = params.begin(); it != params.end(); ++it) {
      if (std::find(order.begin(), order.end(), it.key()) == order.end()) order.push_back(it.key());
    }
    for (const std::string& name : order) {
      const auto& p = params[name];
      const double v = JNum(p, "value"), sd = JNum(p, "sd"), truth = JNum(p, "truth");
      const bool identifiable = p.value("identifiable", true);
      t.AddRow({Cell::Text(name), Cell::Text(p.value("unit", ""), LatexUnit(p.value("unit", ""))),
                identifiable ? Cell::Number(v, 5)
                             : Cell::Text("not identifiable: " + p.value("reason", "")),
                identifiable ? Cell::Number(sd, 5) : Cell::Missing(), Cell::Number(truth, 5),
                identifiable ? Cell::Number(JNum(p, "error_percent"), 3) : Cell::Missing()});
      if (identifiable && std::isfinite(v) && std::isfinite(truth) && truth != 0) {
        data +=
            fmt::format("{} {} {}\n", k, Num(v / truth), Num(std::isfinite(sd) ? sd / truth : 0));
        names += fmt::format("{}{} {}", k ? ", " : "", GnuplotString(name), k);
        tex_names += fmt::format("{}{} {}", k ? ", " : "", GnuplotString(EscapeLatex(name)), k);
        ++k;
      }
    }
  }
  AddTableBlock(sec, ctx, t);
  if (k > 0) {
    const std::string plot =
        IfTex(fmt::format("    set xtics ({})", tex_names),
              fmt::format("    set xtics noenhanced ({})", names)) +
        fmt::format(
            "  set grid ytics\n  set xrange [-0.5:{}]\n"
            "  set ylabel 'estimate / truth'\n  set title {}\n"
            "  set arrow 1 from graph 0, first 1 to graph 1, first 1 nohead lc rgb '#55a868' lw 2\n"
            "  plot datafile using 1:2:3 with yerrorbars pt 7 lc rgb '#4c72b0' title {}",
            k - 0.5,
            L("Estimates ± 1 sd, relative to the truth",
              "Estimates $\\pm 1$ sd, relative to the truth"),
            L("estimate ± sd", "estimate $\\pm$ sd"));
    AddFigureBlock(sec, ctx.AddFigure("estimate-vs-truth", "Estimation: estimates against truth",
                                      "Each identified parameter divided by its true value, "
                                      "with its standard deviation (estimate.json); the green "
                                      "line is the truth.",
                                      data, plot));
  }
  // Residuals, when the folder has them: a table with a time column and residual columns.
  if (fs::is_regular_file(folder / "residuals.csv")) {
    const CsvTable r = ReadCsvFile(folder / "residuals.csv");
    if (r.header.size() >= 2 && !r.rows.empty()) {
      std::string d = "#";
      for (const auto& h : r.header) d += " " + h;
      d += "\n";
      for (size_t i = 0; i < r.rows.size(); ++i) {
        for (size_t c = 0; c < r.header.size(); ++c) {
          if (c) d += ' ';
          d += Num(r.Number(i, c));
        }
        d += "\n";
      }
      // residuals.csv (estimation/estimate_io.h): t_s, then residual_x, residual_y,
      // residual_theta, predicted minus observed in noise sigmas. Other columns are plotted
      // under their own names.
      const bool sigma_units = r.header[0] == "t_s" && r.header.size() == 4 &&
                               r.header[1] == "residual_x" && r.header[2] == "residual_y" &&
                               r.header[3] == "residual_theta";
      std::string plot = fmt::format(
          "  set grid\n  set key top right\n  set xlabel {}\n  set ylabel {}\n"
          "  set title 'Normalized residuals of the fit'\n  plot ",
          r.header[0] == "t_s" ? L("t [s]", "$t$ [s]") : KeyLabel(r.header[0]),
          sigma_units ? L("residual [σ]", "residual [$\\sigma$]") : "'residual'");
      static const char* kLabels[] = {"x", "y", "θ"};
      static const char* kLatexLabels[] = {"$x$", "$y$", "$\\theta$"};
      static const char* kColours[] = {"#4c72b0", "#c44e52", "#55a868", "#8172b2"};
      for (size_t c = 1; c < r.header.size(); ++c) {
        plot += fmt::format(
            "{}datafile using 1:{} with points pt 7 ps 0.3 lc rgb '{}' title {} "
            "noenhanced",
            c > 1 ? ", \\\n       " : "", c + 1, kColours[(c - 1) % 4],
            sigma_units ? L(kLabels[c - 1], kLatexLabels[c - 1])
                        : L(r.header[c], EscapeLatex(r.header[c])));
      }
      AddFigureBlock(
          sec,
          ctx.AddFigure("estimate-residuals", "Estimation: residuals",
                        sigma_units ? "Every fitted pose's residual, predicted minus observed, in "
                                      "units of the noise sigma (x and y position, attitude θ), "
                                      "before the robust loss (residuals.csv). A good fit leaves "
                                      "most within ±3."
                                    : "The fit's residuals (residuals.csv).",
                        d, plot));
    }
  } else {
    sec.Paragraph(
        "The folder has no residuals.csv: only the residual count and reduced "
        "chi-square of estimate.json are shown.");
    ctx.notes().push_back(folder.string() + ": no residuals.csv, no residual plot");
  }
  return sec;
}

Section MonteCarloSection(const fs::path& folder, ReportContext& ctx) {
  const CsvTable runs = ReadCsvFile(folder / "runs.csv");
  nlohmann::json s;
  if (fs::is_regular_file(folder / "summary.json")) s = ReadJson(folder / "summary.json");
  Section sec;
  sec.id = ctx.prefix + "montecarlo";
  sec.title = "Monte-Carlo " + FolderName(folder);
  const int co = runs.Column(metric::kOutcome), ct = runs.Column(metric::kCaptureTime);
  std::map<std::string, int> outcomes = {
      {"CAPTURED", 0}, {"ESCAPED", 0}, {"TIMEOUT", 0}, {"FAULT", 0}, {"INVALID", 0}};
  std::vector<double> tc;
  for (size_t r = 0; r < runs.rows.size(); ++r) {
    const std::string& o = runs.Text(r, co);
    ++outcomes[o];
    if (o == "CAPTURED" && std::isfinite(runs.Number(r, ct))) tc.push_back(runs.Number(r, ct));
  }
  const int n = static_cast<int>(runs.rows.size());
  sec.Paragraph(fmt::format("`recap montecarlo` result: {} finished runs in runs.csv, {} captured.",
                            n, outcomes["CAPTURED"]));

  Table success(ctx.prefix + "mc-success", "Outcomes of the runs (failure modes)");
  success.AddColumn("outcome");
  success.AddColumn("runs");
  success.AddColumn("share", "%");
  for (const auto& [o, count] : outcomes) {
    success.AddRow(
        {Cell::Text(o), Cell::Int(count), Cell::Number(n > 0 ? 100.0 * count / n : NAN, 1)});
  }
  if (s.contains("success") && s["success"].contains("wilson_95")) {
    const auto& w = s["success"]["wilson_95"];
    sec.Paragraph(fmt::format(
        "Success rate {:.1f}% (Wilson 95% interval {:.1f}% to {:.1f}%, "
        "summary.json).",
        100 * JNum(s["success"], "rate"), 100 * w[0].get<double>(), 100 * w[1].get<double>()));
  }
  AddTableBlock(sec, ctx, success);

  if (s.contains(metric::kCaptureTime)) {
    Table t(ctx.prefix + "mc-capture-time", "Capture time over the captured runs (summary.json)",
            "Capture time $t_c$ over the captured runs (\\texttt{summary.json})");
    for (const char* c : {"mean", "min", "median", "p90", "p99", "max"}) t.AddColumn(c, "s");
    std::vector<Cell> row;
    for (const char* c : {"mean", "min", "median", "p90", "p99", "max"}) {
      row.push_back(Cell::Number(JNum(s[metric::kCaptureTime], c), 3));
    }
    t.AddRow(row);
    AddTableBlock(sec, ctx, t);
  }

  if (tc.size() >= 2) {
    std::sort(tc.begin(), tc.end());
    const double lo = tc.front(), hi = tc.back();
    const int bins = std::clamp(static_cast<int>(std::sqrt(tc.size())), 5, 40);
    const double w = hi > lo ? (hi - lo) / bins : 1.0;
    std::vector<int> counts(bins, 0);
    for (double v : tc) counts[std::min(bins - 1, static_cast<int>((v - lo) / w))]++;
    std::string data = "# histogram: bin_centre_s count\n";
    for (int b = 0; b < bins; ++b)
      data += fmt::format("{} {}\n", Num(lo + (b + 0.5) * w), counts[b]);
    data +=
        "\n\n# empirical CDF over all runs: t_c_s fraction_captured_by_t_c (from 0 at the "
        "first capture)\n";
    data += fmt::format("{} 0\n", Num(tc.front()));
    for (size_t i = 0; i < tc.size(); ++i) {
      data += fmt::format("{} {}\n", Num(tc[i]), Num(static_cast<double>(i + 1) / n));
    }
    const std::string plot = fmt::format(
        "  set multiplot layout 1,2 title (paper ? '' : 'Capture time over the captured runs')\n"
        "  set grid\n"
        "  set style fill solid 0.6 border\n  set boxwidth {} absolute\n"
        "  set xlabel L('t_c [s]', '$t_c$ [s]')\n  set ylabel 'runs'\n  set title 'histogram'\n"
        "  plot datafile index 0 using 1:2 with boxes lc rgb '#4c72b0' notitle\n"
        "  set ylabel 'fraction of all runs'\n  set yrange [0:1]\n  set title 'CDF'\n"
        "  plot datafile index 1 using 1:2 with steps lw 2 lc rgb '#c44e52' notitle\n"
        "  unset multiplot",
        Num(w * 0.9));
    AddFigureBlock(sec, ctx.AddFigure("mc-capture-time", "Monte-Carlo: capture time",
                                      "Histogram of t_c over the captured runs and its "
                                      "empirical CDF as a fraction of all runs (runs.csv).",
                                      data, plot));
  }

  if (tc.size() < 2) {
    sec.Paragraph(fmt::format("{} captured run{}: no capture-time histogram or CDF.", tc.size(),
                              tc.size() == 1 ? "" : "s"));
  }

  // Where in the sampled space the capture fails, and how t_c moves with each key.
  constexpr size_t kMaxMapKeys = 6;  // 15 maps
  const std::vector<std::string> keys = SampledKeys(runs);
  if (keys.size() >= 2 && n > 0) {
    std::vector<std::string> mapped = keys;
    if (mapped.size() > kMaxMapKeys) {
      mapped.resize(kMaxMapKeys);
      sec.Paragraph(fmt::format("The study samples {} keys: the outcome maps show the pairs of "
                                "the first {} (runs.csv has them all).",
                                keys.size(), kMaxMapKeys));
      ctx.notes().push_back(folder.string() + ": outcome maps of the first 6 sampled keys only");
    }
    for (size_t i = 0; i < mapped.size(); ++i) {
      for (size_t j = i + 1; j < mapped.size(); ++j) {
        AddFigureBlock(sec, SuccessMapFigure(ctx, runs, mapped[i], mapped[j]));
      }
    }
  }
  if (!keys.empty() && !tc.empty()) {
    std::vector<std::string> shown = keys;
    if (shown.size() > 8) shown.resize(8);
    AddFigureBlock(sec, CaptureTimeByKeyFigure(ctx, runs, shown));
  }

  if (s.contains("correlations") && s["correlations"].is_array() && !s["correlations"].empty()) {
    Table t(ctx.prefix + "mc-sensitivity",
            "Sensitivity: Spearman correlation of each sampled key with t_c and with success",
            "Sensitivity: Spearman's rank correlation $\\rho$ of each sampled key with the "
            "capture time $t_c$ (captured runs) and with success (all runs)");
    t.AddColumn("key");
    t.AddColumn("distribution");
    t.AddColumn("rho with t_c", "", "$\\rho(t_c)$");
    t.AddColumn("rho with success", "", "$\\rho(\\mathrm{success})$");
    std::string data = "# k rho_capture_time rho_success\n", tics, tex_tics;
    int k = 0;
    for (const auto& c : s["correlations"]) {
      const double a = JNum(c, "with_capture_time"), b = JNum(c, "with_success");
      t.AddRow({Cell::Text(c.value("key", "?"), "\\texttt{" + EscapeLatex(c.value("key", "?")) + "}"),
                Cell::Text(c.value("distribution", ""), DistributionLatex(c.value("distribution", ""))),
                Cell::Number(a, 3), Cell::Number(b, 3)});
      data += fmt::format("{} {} {}\n", k, std::isfinite(a) ? Num(a) : "0",
                          std::isfinite(b) ? Num(b) : "0");
      tics += fmt::format("{}{} {}", k ? ", " : "", GnuplotString(c.value("key", "?")), k);
      tex_tics += fmt::format("{}{} {}", k ? ", " : "",
                              GnuplotString("\\texttt{" + EscapeLatex(c.value("key", "?")) + "}"), k);
      ++k;
    }
    AddTableBlock(sec, ctx, t);
    const std::string plot =
        IfTex(fmt::format("    set xtics rotate by -30 ({})", tex_tics),
              fmt::format("    set xtics noenhanced rotate by -30 ({})", tics)) +
        fmt::format(
            "  set style fill solid 0.7 border\n  set yrange [-1:1]\n  set grid ytics\n"
            "  set xrange [-0.6:{}]\n"
            "  set ylabel {}\n"
            "  set title 'Sensitivity of capture time and success to each sampled key'\n"
            "  set boxwidth 0.35\n"
            "  plot datafile using ($1-0.18):2 with boxes lc rgb '#4c72b0' title {}, \\\n"
            "       datafile using ($1+0.18):3 with boxes lc rgb '#c44e52' title 'with success'",
            Num(k - 0.4), L("Spearman ρ", "Spearman $\\rho$"), L("with t_c", "with $t_c$"));
    AddFigureBlock(sec, ctx.AddFigure("mc-sensitivity", "Monte-Carlo: sensitivity",
                                      "Spearman's rank correlation of each sampled key with "
                                      "t_c (captured runs) and with success (all runs), from "
                                      "summary.json.",
                                      data, plot));
  }
  return sec;
}

}  // namespace recap::reports::internal
