// The section of a `recap estimate` folder: the estimates of estimate.json against the truth
// (a table and a figure) and the residuals of residuals.csv (the formats of
// estimation/estimate_io.h).
#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "recap/planner/metrics.h"
#include "recap/reports/csv.h"
#include "study_sections.h"

namespace recap::reports::internal {

namespace fs = std::filesystem;
namespace metric = planner::metric;

Section EstimateSection(const fs::path& folder, ReportContext& ctx) {
  const nlohmann::json est = ReadJson(folder / "estimate.json");
  Section sec;
  sec.id = ctx.prefix + "estimation";
  sec.title = "Estimation " + FolderName(folder);
  std::string lead = "`recap estimate` result";
  if (est.contains("fit")) {
    const auto& f = est["fit"];
    lead += fmt::format(": {} residuals, reduced chi-square {:.3f}, {}",
                        f.contains("residuals") ? f["residuals"].dump() : "?",
                        JsonNumber(f, "reduced_chi2"),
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
  XTics tics;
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
      const double v = JsonNumber(p, "value"), sd = JsonNumber(p, "sd"),
                   truth = JsonNumber(p, "truth");
      const bool identifiable = p.value("identifiable", true);
      t.AddRow({Cell::Text(name), Cell::Text(p.value("unit", ""), LatexUnit(p.value("unit", ""))),
                identifiable ? Cell::Number(v, 5)
                             : Cell::Text("not identifiable: " + p.value("reason", "")),
                identifiable ? Cell::Number(sd, 5) : Cell::Missing(), Cell::Number(truth, 5),
                identifiable ? Cell::Number(JsonNumber(p, "error_percent"), 3) : Cell::Missing()});
      if (identifiable && std::isfinite(v) && std::isfinite(truth) && truth != 0) {
        data += fmt::format("{} {} {}\n", tics.size(), Num(v / truth),
                            Num(std::isfinite(sd) ? sd / truth : 0));
        tics.Add(name, EscapeLatex(name));
      }
    }
  }
  AddTableBlock(sec, ctx, t);
  if (tics.size() > 0) {
    const std::string plot =
        tics.Command() +
        fmt::format(
            "  set grid ytics\n  set xrange [-0.5:{}]\n"
            "  set ylabel 'estimate / truth'\n  set title {}\n"
            "  set arrow 1 from graph 0, first 1 to graph 1, first 1 nohead lc rgb '#55a868' lw 2\n"
            "  plot datafile using 1:2:3 with yerrorbars pt 7 lc rgb '#4c72b0' title {}",
            tics.size() - 0.5,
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

}  // namespace recap::reports::internal
