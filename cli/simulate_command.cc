// `recap simulate SCENARIO [--set key=value ...] [--out DIR] [--force]`
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "recap/planner/output.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"

namespace recap::cli {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::vector<std::string> overrides;
  std::string out;
  bool force = false;
  bool quiet = false;
};

void RunSimulate(const SimulateOptions& opts) {
  planner::ScenarioDocument doc;
  planner::Scenario scenario;
  try {
    doc = planner::ScenarioDocument::FromFile(opts.scenario);
    for (const std::string& assignment : opts.overrides) doc.Set(assignment);
    scenario = doc.Build();
  } catch (const planner::InputError& e) {
    throw UsageError(e.what());
  }
  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path("results") / std::filesystem::path(opts.scenario).stem()
                       : std::filesystem::path(opts.out);
  // Refuse an existing folder before spending time on the run.
  planner::ResultDirectory dir(out, opts.force);
  const planner::RunResult result = planner::Simulate(scenario);
  planner::WriteFileAtomically(dir.Path("summary.json"),
                               planner::SummaryJson(result, doc.ToJson()).dump(2) + "\n");
  planner::WriteFileAtomically(dir.Path("timeseries.csv"), planner::TimeseriesCsv(result, scenario));
  planner::WriteFileAtomically(dir.Path("events.csv"), planner::EventsCsv(result));
  planner::WriteFileAtomically(dir.Path("scenario.toml"), doc.ToToml());
  dir.Commit();
  if (!opts.quiet) {
    fmt::print("{}: {}", scenario.name, planner::HumanSummary(result));
    fmt::print("results in {}/\n", out.string());
  }
}

}  // namespace

void RegisterSimulate(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Simulate one capture and write summary.json, timeseries.csv, events.csv");
  auto opts = std::make_shared<SimulateOptions>();
  cmd->add_option("SCENARIO", opts->scenario, "Scenario file (TOML, docs/scenarios.md)")
      ->required();
  cmd->add_option("--set", opts->overrides,
                  "Override a scenario key, e.g. --set target.offset=0.015 (repeatable)")
      ->type_name("KEY=VALUE");
  cmd->add_option("--out", opts->out, "Result folder (default: results/<scenario name>)");
  cmd->add_flag("--force", opts->force, "Replace the result folder if it exists");
  cmd->add_flag("--quiet", opts->quiet, "Print nothing on success");
  cmd->footer(
      "Exit status 0 whatever the outcome (CAPTURED, ESCAPED, TIMEOUT and FAULT are results,\n"
      "recorded in summary.json); 2 for bad input; 1 for an internal error.");
  cmd->callback([opts] { RunSimulate(*opts); });
}

RECAP_COMMAND(10, RegisterSimulate);

}  // namespace recap::cli
