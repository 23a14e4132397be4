// `recap report RESULT_DIR... [--out DIR] [--force] [--snapshots T,...] [--frames N] [--gif]`
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "recap/reports/report.h"

namespace recap::cli {
namespace {

struct ReportCommandOptions {
  std::vector<std::string> inputs;
  std::string out;
  bool force = false;
  bool quiet = false;
  std::vector<double> snapshots;
  int frames = 300;
  bool gif = false;
  int gif_frames = 120;
  std::string title;
  std::string gnuplot = "gnuplot";
  double timeout = 60.0;
};

void RunReport(const ReportCommandOptions& opts) {
  reports::ReportOptions o;
  for (const std::string& in : opts.inputs) o.inputs.emplace_back(in);
  // One folder: the report goes inside it; several: ./report.
  o.out = !opts.out.empty()         ? std::filesystem::path(opts.out)
          : o.inputs.size() == 1 ? o.inputs.front() / "report"
                                 : std::filesystem::path("report");
  o.force = opts.force;
  o.snapshot_times = opts.snapshots;
  o.animation_frames = opts.frames;
  o.gif_frames = opts.gif ? opts.gif_frames : 0;
  o.title = opts.title;
  o.gnuplot.program = opts.gnuplot;
  o.gnuplot.timeout_s = opts.timeout;
  if (const std::string e = o.Validate(); !e.empty()) throw UsageError(e);
  const reports::ReportSummary s = reports::WriteReport(o);
  if (!opts.quiet) {
    fmt::print("report: {} figures, {} tables in {:.1f} s\n", s.figures.size(), s.tables.size(),
               s.wall_time);
    for (const std::string& note : s.notes) fmt::print("note: {}\n", note);
    fmt::print("report in {}/report.html (and report.md, figures/, tables/)\n",
               s.directory.string());
  }
}

}  // namespace

void RegisterReport(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "report", "Write report.html, report.md, figures and tables from result folders");
  auto opts = std::make_shared<ReportCommandOptions>();
  cmd->add_option("RESULT_DIR", opts->inputs,
                  "Folders written by simulate, tune, estimate or montecarlo")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", opts->out,
                  "Report folder (default: RESULT_DIR/report for one folder, ./report for more)");
  cmd->add_flag("--force", opts->force, "Replace the report folder if it exists");
  cmd->add_option("--snapshots", opts->snapshots,
                  "Times of the Figure 8 snapshots [s], e.g. --snapshots 0,10,20,30,40,45 "
                  "(default: t = 0, round steps, the end)")
      ->delimiter(',');
  cmd->add_option("--frames", opts->frames, "Frames of the HTML animation (default 300)");
  cmd->add_flag("--gif", opts->gif,
                "Also an animated GIF of each capture for talks: animation/capture.gif");
  cmd->add_option("--gif-frames", opts->gif_frames, "Frames of the GIF (default 120, 25 a second)");
  cmd->add_option("--title", opts->title, "Title of the report");
  cmd->add_option("--gnuplot", opts->gnuplot, "The gnuplot program (default: gnuplot in PATH)");
  cmd->add_option("--gnuplot-timeout", opts->timeout,
                  "Seconds before a gnuplot run is killed (default 60)");
  cmd->add_flag("--quiet", opts->quiet, "Print nothing on success");
  cmd->footer(
      "Exit status 0 on success; 2 for bad input (an unknown folder kind, bad options);\n"
      "1 when gnuplot is missing or fails, or for an I/O error.");
  cmd->callback([opts] { RunReport(*opts); });
}

RECAP_COMMAND(50, RegisterReport);

}  // namespace recap::cli
