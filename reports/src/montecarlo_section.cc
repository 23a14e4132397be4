// The section of a `recap montecarlo` folder: outcomes and capture times of runs.csv and
// summary.json (the formats of studies/runner.h, summary.h), where in the sampled space the
// capture fails, how t_c moves with each key, and the rank correlations.
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "recap/planner/metrics.h"
#include "recap/reports/csv.h"
#include "study_sections.h"

namespace recap::reports::internal {

namespace fs = std::filesystem;
namespace metric = planner::metric;
namespace {

// A distribution as the study file writes it (dist = "uniform", min = 6, max = 40), compact
// for a LaTeX table: uniform, min 6, max 40.
std::string DistributionLatex(const std::string& toml) {
  std::string out;
  std::stringstream in(toml);
  for (std::string part; std::getline(in, part, ',');) {
    const size_t eq = part.find('=');
    std::string key = part.substr(0, eq),
                value = eq == std::string::npos ? "" : part.substr(eq + 1);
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
    for (const std::string& k : keys)
      data += fmt::format(" {}", Num(runs.Number(r, runs.Column(k))));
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
    sec.Paragraph(
        fmt::format("Success rate {:.1f}% (Wilson 95% interval {:.1f}% to {:.1f}%, "
                    "summary.json).",
                    100 * JsonNumber(s["success"], "rate"), 100 * w[0].get<double>(),
                    100 * w[1].get<double>()));
  }
  AddTableBlock(sec, ctx, success);

  if (s.contains(metric::kCaptureTime)) {
    Table t(ctx.prefix + "mc-capture-time", "Capture time over the captured runs (summary.json)",
            "Capture time $t_c$ over the captured runs (\\texttt{summary.json})");
    for (const char* c : {"mean", "min", "median", "p90", "p99", "max"}) t.AddColumn(c, "s");
    std::vector<Cell> row;
    for (const char* c : {"mean", "min", "median", "p90", "p99", "max"}) {
      row.push_back(Cell::Number(JsonNumber(s[metric::kCaptureTime], c), 3));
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

  // `recap montecarlo --error-estimate N`: how far the integration may have moved t_c.
  if (fs::is_regular_file(folder / "error_estimate.json")) {
    const nlohmann::json e = ReadJson(folder / "error_estimate.json");
    const auto part = [&e](const char* key) {
      return e.is_object() && e.contains(key) ? e[key] : nlohmann::json::object();
    };
    const nlohmann::json c = part("capture_time_error_s");
    Table t(ctx.prefix + "mc-error-estimate",
            "Integration error of t_c: samples run again at a hundredth of their tolerances "
            "(error_estimate.json)",
            "Integration error of $t_c$: samples run again at a hundredth of their tolerances "
            "(\\texttt{error\\_estimate.json})");
    t.AddColumn("quantity");
    t.AddColumn("value");
    t.AddRow({Cell::Text("samples run again"), Cell::Int(e.value("samples", 0))});
    t.AddRow({Cell::Text("the same outcome"), Cell::Int(e.value("same_outcome", 0))});
    t.AddRow({Cell::Text("the same impacts"), Cell::Int(e.value("same_impacts", 0))});
    for (const char* q : {"median", "p90", "max"}) {
      t.AddRow({Cell::Text(fmt::format("t_c error, {} [s]", q),
                           fmt::format("$t_c$ error, {} [s]", q)),
                Cell::Scientific(JsonNumber(c, q), 1)});
    }
    t.AddRow({Cell::Text("largest onset error [s]"),
              Cell::Scientific(JsonNumber(part("onset_error_s"), "max"), 1)});
    sec.Paragraph(fmt::format(
        "The error of t_c, |t_c - t_c,ref|, over the {} of {} samples that both runs captured "
        "(error_estimate.csv has each one).",
        c.value("runs", 0), e.value("samples", 0)));
    AddTableBlock(sec, ctx, t);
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
    std::string data = "# k rho_capture_time rho_success\n";
    XTics tics;
    for (const auto& c : s["correlations"]) {
      const double a = JsonNumber(c, "with_capture_time"), b = JsonNumber(c, "with_success");
      t.AddRow(
          {Cell::Text(c.value("key", "?"), "\\texttt{" + EscapeLatex(c.value("key", "?")) + "}"),
           Cell::Text(c.value("distribution", ""), DistributionLatex(c.value("distribution", ""))),
           Cell::Number(a, 3), Cell::Number(b, 3)});
      data += fmt::format("{} {} {}\n", tics.size(), std::isfinite(a) ? Num(a) : "0",
                          std::isfinite(b) ? Num(b) : "0");
      tics.Add(c.value("key", "?"), "\\texttt{" + EscapeLatex(c.value("key", "?")) + "}");
    }
    AddTableBlock(sec, ctx, t);
    const std::string plot =
        tics.Command("rotate by -30 ") +
        fmt::format(
            "  set style fill solid 0.7 border\n  set yrange [-1:1]\n  set grid ytics\n"
            "  set xrange [-0.6:{}]\n"
            "  set ylabel {}\n"
            "  set title 'Sensitivity of capture time and success to each sampled key'\n"
            "  set boxwidth 0.35\n"
            "  plot datafile using ($1-0.18):2 with boxes lc rgb '#4c72b0' title {}, \\\n"
            "       datafile using ($1+0.18):3 with boxes lc rgb '#c44e52' title 'with success'",
            Num(tics.size() - 0.4), L("Spearman ρ", "Spearman $\\rho$"),
            L("with t_c", "with $t_c$"));
    AddFigureBlock(sec, ctx.AddFigure("mc-sensitivity", "Monte-Carlo: sensitivity",
                                      "Spearman's rank correlation of each sampled key with "
                                      "t_c (captured runs) and with success (all runs), from "
                                      "summary.json.",
                                      data, plot));
  }
  return sec;
}

}  // namespace recap::reports::internal
