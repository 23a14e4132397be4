// `recap estimate LOG [--estimate mass,inertia,friction,...] [--out DIR]`
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "options.h"
#include "validators.h"
#include "recap/common/output.h"
#include "recap/estimation/estimate_io.h"
#include "recap/estimation/estimator.h"
#include "recap/estimation/observations.h"
#include "recap/common/units.h"

namespace recap::cli {
namespace {

struct EstimateOptions {
  std::string log;
  std::string estimate = "mass,inertia,friction";
  std::string loss = "huber";
  std::string out;
  bool force = false;
  bool quiet = false;
  estimation::EstimationOptions fit;
  double tip_radius = NAN;
  std::string angle_unit;  // empty: the sidecar's, else the columns' names
  double sigma_angle_deg = NAN;  // --sigma-angle-deg; fit.sigma_angle is in radians
  std::vector<std::string> old_sigma_angle;  // --sigma-angle (radians, removed): refused
};

void Print(const estimation::EstimationResult& r, const estimation::ObservationLog& log,
           const std::filesystem::path& out) {
  int trajectories = 0;
  for (const estimation::ImpactWindow& w : r.windows) trajectories += w.linked ? 0 : 1;
  if (!log.skipped_lines.empty()) {
    fmt::print("{} dropout row{} (empty or NaN cells) skipped as missing observations, the "
               "first on line {}\n",
               log.skipped_lines.size(), log.skipped_lines.size() == 1 ? "" : "s",
               log.skipped_lines.front());
  }
  if (log.angles_in_degrees) fmt::print("angles read as degrees (declared) and converted\n");
  fmt::print("{} windows in {} continuous trajector{}, {} poses fitted; sigma {:.3g} m, "
             "{:.3g} rad ({})\n",
             r.windows.size(), trajectories, trajectories == 1 ? "y" : "ies",
             r.residuals.size(), r.sigma_position, r.sigma_angle, r.sigma_source);
  fmt::print("{}", estimation::EstimateMarkdown(r));
  for (const estimation::DeterminedCombination& d : r.combinations) {
    fmt::print("correlated: {} and {} at {:+.4f}: the log determines {} = {:.5g} (+- {:.2g} "
               "%) better than either\n",
               estimation::ParameterName(d.a), estimation::ParameterName(d.b), d.correlation,
               estimation::CombinationName(d), d.value, 100.0 * d.relative_sd);
  }
  int converged_starts = 0;
  for (const estimation::StartRecord& s : r.starts) converged_starts += s.converged ? 1 : 0;
  fmt::print("{} start{}, {} converged, {} distinct minim{}{}\n", r.starts.size(),
             r.starts.size() == 1 ? "" : "s", converged_starts, r.minima.size(),
             r.minima.size() == 1 ? "um" : "a", r.minima.size() > 1 ? ":" : "");
  if (r.minima.size() > 1) {
    for (size_t m = 0; m < r.minima.size(); ++m) {
      std::string at;
      for (const estimation::ParameterEstimate& p : r.parameters) {
        at += fmt::format(" {} {:.5g}", estimation::ParameterName(p.parameter),
                          estimation::Get(r.minima[m].params, p.parameter));
      }
      fmt::print("  {} cost {:.6g} (chi2 +{:.2f}),{} from {} start{}\n",
                 m == 0 ? "answer" : "other ", r.minima[m].cost, r.minima[m].delta_chi2, at,
                 r.minima[m].starts.size(), r.minima[m].starts.size() == 1 ? "" : "s");
    }
  }
  for (const std::string& note : r.notes) fmt::print("note: {}\n", note);
  for (const std::string& w : r.warnings) fmt::print("warning: {}\n", w);
  fmt::print(
      "{} in {} iterations, {:.2f} s; results in {}/\n",
      r.outcome == estimation::Outcome::kNotConverged
          ? "NOT converged"
          : (r.outcome == estimation::Outcome::kEstimated ? "converged"
                                                          : "converged, not all identifiable"),
      r.iterations, r.wall_time, out.string());
}

void RunEstimate(EstimateOptions opts) {
  RefuseRemovedRadianOption("--sigma-angle", opts.old_sigma_angle);
  if (std::isfinite(opts.sigma_angle_deg))
    opts.fit.sigma_angle = opts.sigma_angle_deg * common::kDegToRad;
  estimation::ObservationLog log;
  try {
    opts.fit.estimate = estimation::ParseParameterList(opts.estimate);
    opts.fit.loss = estimation::ParseLoss(opts.loss);
    const estimation::AngleUnit unit = opts.angle_unit.empty()
                                           ? estimation::AngleUnit::kUndeclared
                                           : estimation::ParseAngleUnit(opts.angle_unit);
    log = estimation::ReadObservationLog(opts.log, unit);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (std::isfinite(opts.tip_radius)) opts.fit.tip_radius = {opts.tip_radius, opts.tip_radius};
  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path(opts.log).parent_path() / "estimate"
                       : std::filesystem::path(opts.out);
  common::ResultDirectory dir(out, opts.force);
  // NotIdentifiable (no impact) and bad input are std::invalid_argument: exit status 2.
  const estimation::EstimationResult r = estimation::Estimate(log, opts.fit);
  const std::string table = estimation::EstimateMarkdown(r);
  // An interrupted or failing run must not leave a half-written folder behind: every file
  // goes in at once by Commit().
  common::WriteFileAtomically(dir.Path("estimate.json"),
                               estimation::EstimateJson(r, log, opts.fit).dump(2) + "\n");
  common::WriteFileAtomically(dir.Path("estimate.csv"), estimation::EstimateCsv(r));
  common::WriteFileAtomically(dir.Path("estimate.md"), table);
  common::WriteFileAtomically(dir.Path("residuals.csv"), estimation::ResidualsCsv(r));
  dir.Commit();
  const bool failed = r.outcome == estimation::Outcome::kNotConverged;
  if (!opts.quiet) Print(r, log, out);
  // Not converged: the files say so (outcome "not_converged"), and so do stderr and the
  // status, also with --quiet.
  if (failed) {
    fmt::print(stderr, "recap: estimate: the fit did not converge from any start; no "
               "parameter is reported (outcome not_converged in {}/estimate.json)\n",
               out.string());
    throw CLI::RuntimeError(kExitNotConverged);
  }
}

}  // namespace

void RegisterEstimate(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "estimate", "Fit target mass, inertia and friction to an observation log (Ceres)");
  auto opts = std::make_shared<EstimateOptions>();
  cmd->add_option("LOG", opts->log,
                  "Observation log (CSV, docs/estimation.md); its sidecar .json is read too")
      ->required();
  cmd->add_option("--estimate", opts->estimate,
                  "Parameters to fit: mass,inertia,friction,stiffness,damping")
      ->capture_default_str();
  cmd->add_option("--loss", opts->loss, "Robust loss per pose: huber, cauchy or none")
      ->capture_default_str();
  cmd->add_option("--loss-scale", opts->fit.loss_scale,
                  "Loss threshold in noise sigmas of a pose residual")
      ->capture_default_str()
      ->check(Positive());
  cmd->add_option("--sigma-position", opts->fit.sigma_position,
                  "Target position noise [m] (default: sidecar, else measured)")
      ->check(Positive());
  cmd->add_option("--sigma-angle-deg", opts->sigma_angle_deg,
                  "Target attitude noise [deg] (default: sidecar, else measured)")
      ->check(Positive());
  AddRemovedRadianOption(cmd, "--sigma-angle", opts->old_sigma_angle);
  cmd->add_option("--target-radius", opts->fit.target_radius, "r_t [m] (default: sidecar)")
      ->check(Positive());
  cmd->add_option("--tip-radius", opts->tip_radius, "r_e of both tips [m] (default: sidecar)")
      ->check(Positive());
  cmd->add_option("--mass", opts->fit.fixed.mass, "m_t [kg] when not estimated")
      ->check(Positive());
  cmd->add_option("--inertia", opts->fit.fixed.inertia, "I_t [kg m^2] when not estimated")
      ->check(Positive());
  cmd->add_option("--friction", opts->fit.fixed.friction, "mu when not estimated")
      ->check(NonNegative());
  cmd->add_option("--stiffness", opts->fit.fixed.stiffness, "K_n [N/m] when not estimated")
      ->check(Positive());
  cmd->add_option("--damping", opts->fit.fixed.damping, "C_n [N s/m] when not estimated")
      ->check(NonNegative());
  cmd->add_option("--regularization", opts->fit.fixed.regularization,
                  "epsilon of the friction law [m/s] (default: sidecar, else 1e-4)")
      ->check(Positive());
  cmd->add_option("--start-mass", opts->fit.initial.mass,
                  "Starting m_t [kg] (default: impulse-momentum balance of the log)")
      ->check(Positive());
  cmd->add_option("--start-inertia", opts->fit.initial.inertia,
                  "Starting I_t [kg m^2] (default: m_t r_t^2 / 2)")
      ->check(Positive());
  cmd->add_option("--start-friction", opts->fit.initial.friction, "Starting mu (default 0.3)")
      ->check(NonNegative());
  cmd->add_option("--window-padding", opts->fit.window_padding,
                  "Free flight fitted before and after each impact [s] (default: all of it)")
      ->check(Positive());
  cmd->add_option("--max-window", opts->fit.max_window,
                  "Longer windows are split, each with its own initial state, linked by "
                  "continuity [s]")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_flag("--independent-windows", [opts](std::int64_t) { opts->fit.link_windows = false; },
               "Give every window its own initial state, without continuity links");
  cmd->add_option("--max-step", opts->fit.max_step,
                  "Largest step of the fitted model's RK4 integration [s]")
      ->check(CLI::Range(1e-5, 0.1))
      ->capture_default_str();
  cmd->add_option("--max-iterations", opts->fit.max_iterations, "Iterations per solve")
      ->check(Positive())
      ->capture_default_str();
  cmd->add_option("--starts", opts->fit.starts,
                  "Starting points fitted (1: the default start only; up to 5: a designed set "
                  "over the physical ranges)")
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  cmd->add_flag("--no-profile", [opts](std::int64_t) { opts->fit.profile = false; },
                "Skip the profile-likelihood intervals (covariance sds only)");
  cmd->add_option("--threads", opts->fit.threads,
                  "Fits run in parallel (starts, profile sides); 0: all cores")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  cmd->add_option("--angle-unit", opts->angle_unit,
                  "Unit of the log's angle columns, rad or deg (default: the sidecar's "
                  "units.angle, else the column names)");
  AddResultFolderOptions(cmd, opts->out, opts->force, opts->quiet,
                         "Result folder (default: <log folder>/estimate)");
  cmd->footer(
      "Writes estimate.json, estimate.csv, estimate.md and residuals.csv. Exit status 0 for\n"
      "a converged fit (a parameter the log cannot identify is reported by name as 'not\n"
      "identifiable' instead of a number, outcome \"not_identifiable\"); 2 for bad input or a\n"
      "log without any impact (nothing written); 3 when no start converged (the files are\n"
      "written with outcome \"not_converged\" and no numbers).");
  cmd->callback([opts] { RunEstimate(*opts); });
}

RECAP_COMMAND(30, RegisterEstimate);

}  // namespace recap::cli
