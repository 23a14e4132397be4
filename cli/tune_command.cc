// `recap tune SCENARIO [--params control.theta_h_deg,control.k_h] [--algorithm A]
//                      [--max-evals N] [--study FILE.study.toml [--robust N]]
//                      [--landscape theta_h=10:80:15,k_h=1:20:20] [--out DIR] [--force]`
// Offline tuning of the controller's parameters (tuning/tuning.h, docs/tuning.md).
#include <fmt/core.h>
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "batch.h"
#include "commands.h"
#include "options.h"
#include "recap/common/format.h"
#include "recap/common/output.h"
#include "recap/common/version.h"
#include "recap/optimization/minimize.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"
#include "recap/studies/study.h"
#include "recap/tuning/tuning.h"
#include "recap/tuning/tuning_io.h"
#include "recap/common/units.h"

namespace recap::cli {
namespace {

using common::FormatNumber;
using tuning::TuningEvaluation;

struct TuneOptions {
  std::string scenario;
  std::vector<std::string> overrides;
  std::string params = "control.theta_h_deg,control.k_h";
  std::string bounds;
  std::string algorithm = "auto";
  int max_evals = 60;
  double xtol = 1e-4, ftol = 1e-6, global_fraction = 0.7, fd_step = 2e-3;
  std::uint64_t seed = 1;
  double max_force = INFINITY, max_torque = INFINITY, max_attitude_deg = INFINITY;
  int robust = 0;
  std::string study;
  std::string spread;
  double quantile = -1;
  std::uint64_t robust_seed = 1;
  int threads = 0;
  std::string landscape;
  bool no_shorten = false;
  std::string out;
  bool force = false;
  bool quiet = false;
  double progress_interval = 10.0;  // [s] between progress lines in a log (batch.h)
};

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) items.push_back(item);
  return items;
}

double ParseNumber(const std::string& text, const std::string& what) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw UsageError(fmt::format("{}: '{}' is not a number", what, text));
}

// "name=a:b[:c]" -> name and its numbers.
std::pair<std::string, std::vector<double>> ParseAssignment(const std::string& item,
                                                            const std::string& option,
                                                            size_t count) {
  const size_t eq = item.find('=');
  if (eq == std::string::npos)
    throw UsageError(fmt::format("{} '{}': expected NAME={}", option, item,
                                 count == 2 ? "LOW:HIGH" : "LOW:HIGH:POINTS"));
  std::vector<double> numbers;
  std::stringstream in(item.substr(eq + 1));
  for (std::string part; std::getline(in, part, ':');) numbers.push_back(ParseNumber(part, option));
  if (numbers.size() != count)
    throw UsageError(fmt::format("{} '{}': expected {} numbers separated by ':'", option, item,
                                 count));
  return {item.substr(0, eq), numbers};
}

// The scenario key of a --params, --bounds or --landscape name (a key or its alias).
std::string ParameterNamed(const std::string& name, const std::string& option) {
  try {
    return tuning::ParameterKey(name);
  } catch (const std::invalid_argument& e) {
    throw UsageError(option + ": " + e.what());
  }
}

tuning::TargetSpread ParseSpread(const std::string& text) {
  tuning::TargetSpread s;
  for (const std::string& item : SplitList(text)) {
    const size_t eq = item.find('=');
    const std::string name = item.substr(0, eq);
    const double v = eq == std::string::npos ? NAN : ParseNumber(item.substr(eq + 1), "--spread");
    double* spread = s.Named(name);
    if (spread == nullptr)
      throw UsageError(fmt::format(
          "--spread '{}': expected NAME=VALUE with NAME mass, inertia, friction, spin or offset",
          item));
    *spread = v;
  }
  return s;
}

std::string Describe(const std::vector<double>& values,
                     const std::vector<tuning::ParameterRange>& params) {
  return tuning::DescribeValues(values, params);
}

// tuned.toml: the base scenario (with its --set overrides) and the tuned values, resolved,
// behind a header that says how it was made. `recap simulate tuned.toml` replays the point.
std::string TunedToml(const planner::ScenarioDocument& base, const TuneOptions& opts,
                      const std::vector<tuning::ParameterRange>& params,
                      const TuningEvaluation& best, const std::string& how) {
  planner::ScenarioDocument doc = base;
  std::string values;
  for (size_t i = 0; i < params.size() && i < best.values.size(); ++i) {
    const std::string& key = params[i].key;
    doc.Set(key + "=" + FormatNumber(best.values[i]));
    values += fmt::format("{}{} = {}", i ? ", " : "", key, FormatNumber(best.values[i]));
  }
  std::string header = fmt::format(
      "# tuned.toml: written by recap {} tune.\n"
      "# Base scenario: {}",
      common::RecapVersion(), opts.scenario);
  for (const std::string& o : opts.overrides) header += " --set " + o;
  header += fmt::format("\n# {}.\n# Tuned values: {}.\n", how, values);
  header += fmt::format(
      "# The tuned point: {} (peak contact force {:.3f} N, peak joint torque {:.3f} N m).\n",
      std::isfinite(best.capture_time)
          ? fmt::format("{} at t_c = {} s", best.outcome, FormatNumber(best.capture_time))
          : best.outcome,
      best.peak_contact_force, best.peak_joint_torque);
  header += best.samples > 1 || !opts.study.empty() || !opts.spread.empty()
                ? fmt::format("# Robust objective over {} samples of {}; `recap simulate "
                              "tuned.toml` runs the nominal scenario.\n",
                              best.samples, opts.study.empty() ? "--spread " + opts.spread
                                                               : opts.study)
                : "# `recap simulate tuned.toml` replays this point.\n";
  return header + "\n" + doc.ToToml();
}

std::vector<std::string> TuningWarnings(const planner::Scenario& scenario, const TuneOptions& opts,
                                        const std::vector<tuning::ParameterRange>& params,
                                        const TuningEvaluation& point,
                                        const std::vector<std::string>& notes) {
  std::vector<std::string> w = tuning::TuningWarnings(
      scenario, opts.max_force, opts.max_torque, opts.max_attitude_deg, params, point);
  w.insert(w.begin(), notes.begin(), notes.end());
  return w;
}

std::string PeaksText(const TuningEvaluation& e, const planner::Scenario& scenario) {
  return fmt::format("peak contact force {:.3f} N, peak joint torque {:.3f} N m (tau_max {} N m)",
                     e.peak_contact_force, e.peak_joint_torque,
                     FormatNumber(scenario.control.tau_max));
}

std::string TimeText(const TuningEvaluation& e) {
  return std::isfinite(e.capture_time) ? fmt::format("t_c = {:.3f} s", e.capture_time)
                                       : std::string("no capture");
}

void RunTune(const TuneOptions& opts) {
  planner::ScenarioDocument doc;
  planner::Scenario scenario;
  try {
    doc = planner::ScenarioDocument::FromFile(opts.scenario);
    for (const std::string& assignment : opts.overrides) doc.Set(assignment);
    scenario = doc.Build();
  } catch (const common::ParseError& e) {
    throw UsageError(e.what());
  }

  tuning::TuningOptions t;
  std::vector<std::string> keys;
  for (const std::string& name : SplitList(opts.params))
    keys.push_back(ParameterNamed(name, "--params"));
  t.parameters = tuning::RangesOf(keys);
  for (const std::string& item : SplitList(opts.bounds)) {
    const auto [name, numbers] = ParseAssignment(item, "--bounds", 2);
    const std::string key = ParameterNamed(name, "--bounds");
    if (!tuning::SetBounds(t.parameters, key, numbers[0], numbers[1]))
      throw UsageError(fmt::format("--bounds {}: {} is not in --params", item, key));
  }
  if (const tuning::ParameterRange* r = tuning::FirstWithoutBounds(t.parameters))
    throw UsageError(fmt::format("--params {}: {} has no tuning range in the schema: give "
                                 "--bounds {}=LOW:HIGH",
                                 opts.params, r->key, r->key));
  std::vector<tuning::LandscapeAxis> axes;
  for (const std::string& item : SplitList(opts.landscape)) {
    const auto [name, numbers] = ParseAssignment(item, "--landscape", 3);
    if (numbers[2] < 1 || numbers[2] != std::floor(numbers[2]))
      throw UsageError(fmt::format("--landscape {}: POINTS must be a whole number >= 1", item));
    axes.push_back({{ParameterNamed(name, "--landscape"), numbers[0], numbers[1]},
                    static_cast<int>(numbers[2])});
  }
  t.constraints.max_contact_force = opts.max_force;
  t.constraints.max_joint_torque = opts.max_torque;
  t.constraints.max_base_attitude = opts.max_attitude_deg * common::kDegToRad;
  // Robust mode: the study's distributions (or the --spread shorthand's) over the scenario.
  std::vector<std::string> notes;
  if (!opts.study.empty() && !opts.spread.empty())
    throw UsageError("--study and --spread: give one (--spread is a shorthand for a study)");
  if (opts.robust < 0) throw UsageError(fmt::format("--robust {}: allowed >= 1", opts.robust));
  if (!opts.spread.empty() && opts.robust < 1)
    throw UsageError("--spread needs --robust N (the number of samples)");
  if (opts.robust > 0 && opts.study.empty() && opts.spread.empty())
    throw UsageError(fmt::format(
        "--robust {}: robust tuning needs the samples' distributions: --study FILE.study.toml "
        "or --spread mass=...,friction=...",
        opts.robust));
  try {
    if (!opts.study.empty()) {
      auto study = std::make_shared<studies::Study>(studies::Study::FromFile(opts.study));
      if (study->base().Hash() != doc.Hash())
        notes.push_back(fmt::format(
            "the study's base scenario ({}{}) differs from {}: its distributions apply to {}",
            study->scenario_path(), study->overrides().empty() ? "" : " with its [study] set",
            opts.scenario, opts.scenario));
      t.robust.study = std::move(study);
    } else if (!opts.spread.empty()) {
      t.robust.study = std::make_shared<studies::Study>(
          tuning::SpreadStudy(doc, ParseSpread(opts.spread), opts.robust, opts.robust_seed));
    }
  } catch (const UsageError&) {
    throw;  // already names the option (ParseSpread)
  } catch (const common::ParseError& e) {
    throw UsageError(e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError(fmt::format("--spread {}: {}", opts.spread, e.what()));
  }
  t.robust.samples = opts.robust;
  t.robust.quantile = opts.quantile;
  t.optimizer.algorithm = opts.algorithm;
  t.optimizer.max_evaluations = opts.max_evals;
  t.optimizer.xtol_rel = opts.xtol;
  t.optimizer.ftol_rel = opts.ftol;
  t.optimizer.global_fraction = opts.global_fraction;
  t.optimizer.fd_step = opts.fd_step;
  t.optimizer.seed = opts.seed;
  t.threads = ChooseThreads(opts.threads).threads;  // 0: the allocation (batch.h)
  t.shorten_runs = !opts.no_shorten;
  t.cancel = &g_interrupted;
  if (axes.empty()) {
    if (const std::string e = t.Validate(doc); !e.empty()) throw UsageError(e);
    const bool constrained = std::isfinite(opts.max_force) || std::isfinite(opts.max_torque) ||
                             std::isfinite(opts.max_attitude_deg);
    if (!optimization::IsKnownAlgorithm(opts.algorithm, constrained))
      throw UsageError(fmt::format(
          "--algorithm {}: unknown{}; allowed bobyqa, cobyla, sbplx, neldermead, direct-l, crs2, "
          "isres, mlsl, GLOBAL+LOCAL (e.g. direct-l+bobyqa), auto, ipopt",
          opts.algorithm, constrained ? " or ignores the constraints (use cobyla, isres, "
                                        "isres+cobyla, auto or ipopt)" : ""));
  }

  const std::filesystem::path out =
      opts.out.empty()
          ? std::filesystem::path("results") /
                (std::filesystem::path(opts.scenario).stem().string() + "-tune")
          : std::filesystem::path(opts.out);
  common::ResultDirectory dir(out, opts.force);

  // Ctrl-C or a batch system's SIGTERM (g_interrupted, batch.h): the running simulations and
  // the optimiser stop, the best so far is written.
  g_interrupted = false;
  std::optional<InterruptGuard> interrupt;
  interrupt.emplace(/*also_sigterm=*/true);
  const bool progress = !opts.quiet && isatty(STDERR_FILENO);
  CheckProgressInterval(opts.progress_interval);
  Progress evaluations("tune", "evaluations", !opts.quiet, opts.progress_interval);
  nlohmann::json summary =
      tuning::TuneJson(doc.ToJson(), opts.scenario, t, opts.max_attitude_deg);
  const auto start = std::chrono::steady_clock::now();

  if (!axes.empty()) {
    std::vector<tuning::ParameterRange> params;
    for (const tuning::LandscapeAxis& a : axes) params.push_back(a.range);
    if (progress) fmt::print(stderr, "evaluating a grid of {} points...\n", [&] {
        int n = 1;
        for (const auto& a : axes) n *= a.points;
        return n;
      }());
    std::vector<TuningEvaluation> grid;
    try {
      grid = tuning::EvaluateLandscape(doc, axes, t);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    if (grid.empty()) throw std::runtime_error("interrupted: the landscape was not written");
    common::WriteFileAtomically(dir.Path("landscape.csv"),
                                tuning::TuningHistoryCsv(grid, params));
    const TuningEvaluation* best = &grid.front();
    for (const TuningEvaluation& e : grid)
      if (e.objective < best->objective) best = &e;
    tuning::AddLandscapeResult(
        &summary, grid, params,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    // The grid's own range is the box of a landscape.
    const std::vector<std::string> warnings =
        TuningWarnings(scenario, opts, params, *best, notes);
    summary["warnings"] = warnings;
    common::WriteFileAtomically(dir.Path("tune.json"), summary.dump(2) + "\n");
    common::WriteFileAtomically(
        dir.Path("tuned.toml"),
        TunedToml(doc, opts, params, *best,
                  fmt::format("The best point of a landscape of {} grid points", grid.size())));
    dir.Commit();
    interrupt.reset();
    if (!opts.quiet) {
      fmt::print("{}: {} grid points in {:.1f} s; best {}: {}\n", scenario.name, grid.size(),
                 summary["wall_time_s"].get<double>(), Describe(best->values, params),
                 TimeText(*best));
      fmt::print("  peaks:   {}\n", PeaksText(*best, scenario));
      for (const std::string& w : warnings) fmt::print("warning: {}\n", w);
      fmt::print("results in {}/ (tuned.toml: the best point as a scenario)\n", out.string());
    }
    return;
  }

  evaluations.Start(opts.max_evals, 0);
  auto observer = [&](const TuningEvaluation& e, const TuningEvaluation& best) {
    evaluations.Update(e.index + 1, fmt::format("best {} ({})", TimeText(best),
                                                Describe(best.values, t.parameters)));
  };
  tuning::TuningResult r;
  try {
    r = tuning::Tune(doc, t, observer);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  evaluations.Finish();
  tuning::AddTuneResult(&summary, r, t, opts.max_attitude_deg, g_interrupted);
  const TuningEvaluation& shown = r.best_true ? *r.best_true : r.best;
  const TuningEvaluation tuned = tuning::TunedPoint(r);
  const std::vector<std::string> warnings =
      TuningWarnings(scenario, opts, t.parameters, tuned, notes);
  summary["warnings"] = warnings;
  common::WriteFileAtomically(dir.Path("tune.json"), summary.dump(2) + "\n");
  common::WriteFileAtomically(dir.Path("history.csv"),
                              tuning::TuningHistoryCsv(r.history, t.parameters));
  common::WriteFileAtomically(
      dir.Path("tuned.toml"),
      TunedToml(doc, opts, t.parameters, tuned,
                fmt::format("Tuned {} by {} in {} evaluations ({}{})", opts.params,
                            r.optimizer.algorithm, r.history.size(),
                            summary["status"].get<std::string>(),
                            r.feasible ? "" : ", no feasible point")));
  dir.Commit();
  interrupt.reset();
  if (!opts.quiet) {
    fmt::print("{}: {} ({}, {} evaluations, {:.1f} s{})\n", scenario.name,
               summary["status"].get<std::string>(), r.optimizer.algorithm, r.history.size(),
               r.wall_time, r.feasible ? "" : ", no feasible point");
    fmt::print("  best:    {}: {}{}\n", Describe(r.best.values, t.parameters), TimeText(shown),
               r.best_true ? fmt::format(" (surrogate {:.3f} s)", r.best.objective) : "");
    fmt::print("  peaks:   {}\n", PeaksText(tuned, scenario));
    fmt::print("  nominal: {}: {}\n", Describe(r.nominal.values, t.parameters),
               TimeText(r.nominal));
    for (const std::string& w : warnings) fmt::print("warning: {}\n", w);
    fmt::print("results in {}/ (tuned.toml: the tuned scenario)\n", out.string());
  }
}

}  // namespace

void RegisterTune(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "tune",
      "Tune controller keys (theta_h, k_h, ...) for the fastest capture, nominal or over a "
      "study (tune.json)");
  auto o = std::make_shared<TuneOptions>();
  cmd->add_option("SCENARIO", o->scenario, "Scenario file (TOML, docs/scenarios.md)")->required();
  cmd->add_option("--set", o->overrides, "Override a scenario key (repeatable)")
      ->type_name("KEY=VALUE");
  cmd->add_option("--params", o->params,
                  "Scenario keys to tune, comma-separated; aliases theta_p, theta_h, k_h, "
                  "approach_speed (docs/tuning.md)")->capture_default_str();
  cmd->add_option("--bounds", o->bounds,
                  "Bounds in file units, e.g. control.theta_h_deg=10:80,k_h=1:20 (defaults: the "
                  "schema's tuning range, docs/scenarios.md)");
  cmd->add_option("--algorithm", o->algorithm,
                  "bobyqa, cobyla, sbplx, neldermead, direct-l, crs2, isres, mlsl, GLOBAL+LOCAL, "
                  "auto (direct-l+bobyqa; isres+cobyla with constraints) or ipopt")
      ->capture_default_str();
  cmd->add_option("--max-evals", o->max_evals, "Budget of objective evaluations")
      ->capture_default_str();
  cmd->add_option("--xtol", o->xtol, "Relative tolerance on the scaled parameters")
      ->capture_default_str();
  cmd->add_option("--ftol", o->ftol, "Relative tolerance on the objective")->capture_default_str();
  cmd->add_option("--global-fraction", o->global_fraction,
                  "Share of the budget for the global stage of GLOBAL+LOCAL")
      ->capture_default_str();
  cmd->add_option("--fd-step", o->fd_step,
                  "Ipopt: central-difference step on the [0, 1]-scaled parameters")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the stochastic NLopt methods")->capture_default_str();
  cmd->add_option("--max-force", o->max_force, "Constraint: peak contact force <= F [N]");
  cmd->add_option("--max-torque", o->max_torque, "Constraint: peak joint torque <= T [N m]");
  cmd->add_option("--max-attitude-deg", o->max_attitude_deg,
                  "Constraint: peak base attitude |theta0| <= A [deg]");
  cmd->add_option("--study", o->study,
                  "Robust mode: the objective over this study file's [distributions] applied to "
                  "SCENARIO (docs/montecarlo.md), the samples of recap montecarlo");
  cmd->add_option("--robust", o->robust,
                  "Robust mode: N samples per evaluation (with --study: its first N; default all)");
  cmd->add_option("--spread", o->spread,
                  "Shorthand for a study: truncated-normal spreads of mass, inertia, friction, "
                  "spin (relative sd) and offset (sd [m]), e.g. "
                  "mass=0.1,friction=0.2,offset=0.005");
  cmd->add_option("--quantile", o->quantile, "Robust statistic: this quantile (default: mean)");
  cmd->add_option("--robust-seed", o->robust_seed,
                  "Seed of the --spread study (a study file has its own)")->capture_default_str();
  cmd->add_option("--threads", o->threads,
                  "Threads for robust samples and grids (0: the CPUs it may run on, at most "
                  "OMP_NUM_THREADS/SLURM_CPUS_PER_TASK)")
      ->capture_default_str();
  AddProgressIntervalOption(cmd, o->progress_interval);
  cmd->add_option("--landscape", o->landscape,
                  "Evaluate a grid instead, e.g. control.theta_h_deg=10:80:15,k_h=1:20:20 "
                  "(landscape.csv)");
  cmd->add_flag("--no-shorten", o->no_shorten,
                "Run every evaluation to t_max (default, nominal or --quantile: stop runs at "
                "1.5 x the best t_c + dwell + 1 s; docs/tuning.md)");
  AddResultFolderOptions(cmd, o->out, o->force, o->quiet,
                         "Result folder (default: results/<scenario>-tune)");
  cmd->footer(
      "Writes tune.json (best parameters, objective, t_c, constraints, warnings, evaluations,\n"
      "wall time, options, the scenario's own parameters for comparison), history.csv and\n"
      "tuned.toml (the scenario with the tuned values: recap simulate tuned.toml replays it);\n"
      "warns when the tuned point saturates tau_max, meets a constraint or sits on a bound.\n"
      "Ctrl-C stops and keeps the best so far. docs/tuning.md explains the objective and options.");
  cmd->callback([o] { RunTune(*o); });
}

RECAP_COMMAND(20, RegisterTune);

}  // namespace recap::cli
