// `recap report`: a report a person can read, and figures and tables they can paste, made
// from the result folders of recap simulate, tune, estimate and montecarlo.
//
//   ReportOptions o;
//   o.inputs = {"results/paper-simulation"};
//   o.out = "results/paper-simulation/report";
//   ReportSummary s = WriteReport(o);   // throws std::invalid_argument for bad input
//
// What it writes into `out` (docs/reports.md):
//   report.html   one self-contained file: inline CSS, inline SVG figures, an inline-JS
//                 player of the capture; it loads nothing (no network, no other file) and
//                 links the figure files only as downloads
//   report.md     the same text, tables in Markdown, figures as links to figures/*.svg
//   figures/      per figure NAME: NAME.svg, NAME.png, NAME.gp (the gnuplot script that
//                 made both; rerun it there to restyle) and NAME.dat (its data)
//                 NAME.pdf (one column, vector), latex/NAME.tex + latex/NAME.pdf (cairolatex)
//   tables/       per table NAME: NAME.csv (full precision), NAME.md, NAME.tex (booktabs,
//                 siunitx)
//   report.tex    every paragraph, table and figure in one LaTeX document (pdflatex)
//   animation/    with gif_frames > 0: an animated GIF of each capture (for talks)
//
// The kind of each input folder is detected from the files in it (DetectResultKind). Figures
// are drawn by gnuplot (gnuplot.h), one child process per figure; a missing gnuplot is a
// GnuplotError that says what to install. The output folder is staged and renamed into
// place (common::ResultDirectory), so a failed report never leaves half a folder; an
// existing one is replaced only with `force`.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "recap/dynamics/model.h"
#include "recap/reports/gnuplot.h"

namespace recap::reports {

enum class ResultKind { kUnknown, kSimulate, kTune, kEstimate, kMonteCarlo };
const char* ToString(ResultKind kind);
// simulate: timeseries.csv + summary.json; tune: tune.json; estimate: estimate.json;
// montecarlo: runs.csv.
ResultKind DetectResultKind(const std::filesystem::path& folder);

struct ReportOptions {
  std::vector<std::filesystem::path> inputs;  // result folders, in report order
  std::filesystem::path out;                  // the report folder
  bool force = false;                         // replace `out` if it exists
  std::string title;                          // "" : from the inputs
  // Times of the snapshots of Figure 8 [s]; empty: t = 0, round steps, and the end.
  std::vector<double> snapshot_times;
  int animation_frames = 300;  // frames of the HTML player (decimated from the time series)
  // Frames of an animated GIF of each capture for talks (animation/NAME.gif, drawn by
  // gnuplot's gif terminal, with its .gp and .dat); 0: none.
  int gif_frames = 0;
  GnuplotOptions gnuplot;
  std::string Validate() const;  // "" when valid
};

struct ReportSummary {
  std::filesystem::path directory;
  std::vector<std::string> figures;  // names (figures/NAME.svg ...), in report order
  std::vector<std::string> tables;   // names (tables/NAME.csv ...)
  std::vector<std::string> notes;    // what could not be shown, and why
  double wall_time = 0.0;            // [s]
};

// Throws std::invalid_argument for invalid options or an input folder of unknown kind,
// GnuplotError when gnuplot is missing or fails, std::runtime_error for I/O failures.
ReportSummary WriteReport(const ReportOptions& options);

// The drawing of the chaser at configuration q = [x0, y0, θ0, φ...] (MODEL.md 2): the base
// outline (a rectangle of robot.base.size about the base centre of mass, turned by θ0) and
// per arm the joint positions p_k1 ... followed by the tip centre.
struct ChaserDrawing {
  std::array<Eigen::Vector2d, 4> base_corners;
  std::array<std::vector<Eigen::Vector2d>, dynamics::kNumArms> arm_points;
};
ChaserDrawing DrawChaser(const dynamics::Robot& robot, const Eigen::VectorXd& q);

}  // namespace recap::reports
