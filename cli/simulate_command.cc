// `recap simulate SCENARIO [--set key=value ...] [--out DIR] [--force]`
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "options.h"
#include "validators.h"
#include "recap/common/output.h"
#include "recap/planner/observation_log.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/reports/report.h"
#include "recap/studies/study.h"
#include "recap/common/units.h"

namespace recap::cli {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::vector<std::string> overrides;
  std::string out;
  bool force = false;
  bool quiet = false;
  std::string study;   // --study: replay one sample of a Monte-Carlo study (docs/montecarlo.md)
  int64_t sample = -1;  // --sample
  planner::ObservationOptions observe{.rate_hz = 0.0};  // --observe: observations.csv
  bool report = false;  // --report: also write DIR/report (recap report)
  bool error_estimate = false;  // --error-estimate: a second run at 1/100 of the tolerances
  double noise_angle_deg = 0.0;  // --noise-angle-deg; observe.noise_angle is in radians
  std::vector<std::string> old_noise_angle;  // --noise-angle (radians, removed): refused
};

void RunSimulate(SimulateOptions opts) {
  RefuseRemovedRadianOption("--noise-angle", opts.old_noise_angle);
  opts.observe.noise_angle = opts.noise_angle_deg * common::kDegToRad;
  planner::ScenarioDocument doc;
  planner::Scenario scenario;
  std::string name = opts.scenario;  // names the default result folder
  try {
    if (!opts.study.empty()) {
      if (!opts.scenario.empty()) throw UsageError("give SCENARIO or --study, not both");
      const studies::Study study = studies::Study::FromFile(opts.study);
      if (opts.sample < 0 || opts.sample >= study.samples()) {
        throw UsageError(fmt::format("--sample {} is not a sample of {}: allowed 0 to {}",
                                     opts.sample, opts.study, study.samples() - 1));
      }
      doc = study.Resolve(opts.sample);
      name = fmt::format("{}-sample-{}.toml",
                         std::filesystem::path(opts.study).stem().stem().string(), opts.sample);
    } else {
      if (opts.scenario.empty()) throw UsageError("SCENARIO is required (or --study and --sample)");
      if (opts.sample >= 0) throw UsageError("--sample needs --study");
      doc = planner::ScenarioDocument::FromFile(opts.scenario);
    }
    for (const std::string& assignment : opts.overrides) doc.Set(assignment);
    scenario = doc.Build();
  } catch (const common::ParseError& e) {
    throw UsageError(e.what());
  }
  // The log takes the output samples on its grid (docs/estimation.md).
  if (opts.observe.rate_hz > 0.0) scenario.run.output_rate = opts.observe.rate_hz;
  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path("results") / std::filesystem::path(name).stem()
                       : std::filesystem::path(opts.out);
  // Refuse an existing folder before spending time on the run.
  common::ResultDirectory dir(out, opts.force);
  const planner::RunResult result = planner::Simulate(scenario);
  nlohmann::json summary = planner::SummaryJson(result, doc.ToJson());
  std::optional<planner::ErrorEstimate> error;
  if (opts.error_estimate) {
    error = planner::EstimateIntegrationError(scenario, result);
    summary["error_estimate"] = planner::ErrorEstimateJson(*error);
  }
  common::WriteFileAtomically(dir.Path("summary.json"), summary.dump(2) + "\n");
  common::WriteFileAtomically(dir.Path("timeseries.csv"), planner::TimeseriesCsv(result, scenario));
  common::WriteFileAtomically(dir.Path("events.csv"), planner::EventsCsv(result));
  common::WriteFileAtomically(dir.Path("scenario.toml"), doc.ToToml());
  if (opts.observe.rate_hz > 0.0) {
    common::WriteFileAtomically(dir.Path("observations.csv"),
                                 planner::ObservationCsv(result, scenario, opts.observe));
    common::WriteFileAtomically(
        dir.Path("observations.json"),
        planner::ObservationSidecar(scenario, opts.observe).dump(2) + "\n");
  }
  dir.Commit();
  if (!opts.quiet) {
    fmt::print("{}: {}", scenario.name, planner::HumanSummary(result));
    if (error) {
      fmt::print(
          "integration error estimate (rerun at rtol {:.1e}, atol {:.1e}): {}\n",
          error->reference_rtol, error->reference_atol,
          !error->same_outcome ? "the outcome changes: the tolerances are too loose"
          : !error->same_impacts
              ? "the impact sequence changes: the tolerances are too loose"
              : fmt::format("t_c {:.2g} s, onsets {:.2g} s", error->capture_time, error->onsets));
    }
    fmt::print("results in {}/\n", out.string());
  }
  if (opts.report) {
    reports::ReportOptions ro;
    ro.inputs = {out};
    ro.out = out / "report";
    ro.force = true;  // the result folder was just written: its report is ours to replace
    const reports::ReportSummary summary = reports::WriteReport(ro);
    if (!opts.quiet) fmt::print("report in {}/report.html\n", summary.directory.string());
  }
}

}  // namespace

void RegisterSimulate(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Simulate one capture and write summary.json, timeseries.csv, events.csv");
  auto opts = std::make_shared<SimulateOptions>();
  cmd->add_option("SCENARIO", opts->scenario, "Scenario file (TOML, docs/scenarios.md)");
  cmd->add_option("--study", opts->study,
                  "Replay sample --sample of this Monte-Carlo study instead of SCENARIO");
  cmd->add_option("--sample", opts->sample, "Sample index for --study (0-based)");
  cmd->add_option("--set", opts->overrides,
                  "Override a scenario key, e.g. --set target.offset=0.015 (repeatable)")
      ->type_name("KEY=VALUE");
  AddResultFolderOptions(cmd, opts->out, opts->force, opts->quiet,
                         "Result folder (default: results/<scenario name>)");
  cmd->add_flag("--error-estimate", opts->error_estimate,
                "Run again at 1/100 of the tolerances and put the differences of t_c and of the "
                "impact onsets into summary.json (error_estimate)");
  cmd->add_flag("--report", opts->report,
                "Also write the report (report.html, figures, tables) into DIR/report");
  auto* observe = cmd->add_option("--observe", opts->observe.rate_hz,
                                  "Also write observations.csv/.json sampled at RATE_HZ "
                                  "(docs/estimation.md; sets run.output_rate)")
                      ->type_name("RATE_HZ")
                      ->check(Positive());
  cmd->add_option("--noise-position", opts->observe.noise_position,
                  "Observed target position noise sigma [m]")
      ->needs(observe)
      ->check(NonNegative());
  cmd->add_option("--noise-angle-deg", opts->noise_angle_deg,
                  "Observed target attitude noise sigma [deg]")
      ->needs(observe)
      ->check(NonNegative());
  AddRemovedRadianOption(cmd, "--noise-angle", opts->old_noise_angle);
  cmd->add_option("--seed", opts->observe.seed, "Seed of the observation noise")->needs(observe);
  cmd->footer(
      "Exit status 0 whatever the outcome (CAPTURED, ESCAPED, TIMEOUT and FAULT are results,\n"
      "recorded in summary.json); 2 for bad input; 1 for an internal error.");
  cmd->callback([opts] { RunSimulate(*opts); });
}

RECAP_COMMAND(10, RegisterSimulate);

}  // namespace recap::cli
