// `recap estimate LOG [--estimate mass,inertia,friction,...] [--out DIR]`
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.h"
#include "validators.h"
#include "recap/estimation/estimate_io.h"
#include "recap/estimation/estimator.h"
#include "recap/estimation/observations.h"
#include "recap/planner/output.h"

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
};

void RunEstimate(EstimateOptions opts) {
  estimation::ObservationLog log;
  try {
    opts.fit.estimate = estimation::ParseParameterList(opts.estimate);
    opts.fit.loss = estimation::ParseLoss(opts.loss);
    log = estimation::ReadObservationLog(opts.log);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (std::isfinite(opts.tip_radius)) opts.fit.tip_radius = {opts.tip_radius, opts.tip_radius};
  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path(opts.log).parent_path() / "estimate"
                       : std::filesystem::path(opts.out);
  planner::ResultDirectory dir(out, opts.force);
  // NotIdentifiable (no impact) and bad input are std::invalid_argument: exit status 2.
  const estimation::EstimationResult r = estimation::Estimate(log, opts.fit);
  const std::string table = estimation::EstimateMarkdown(r);
  planner::WriteFileAtomically(dir.Path("estimate.json"),
                               estimation::EstimateJson(r, log, opts.fit).dump(2) + "\n");
  planner::WriteFileAtomically(dir.Path("estimate.csv"), estimation::EstimateCsv(r));
  planner::WriteFileAtomically(dir.Path("estimate.md"), table);
  planner::WriteFileAtomically(dir.Path("residuals.csv"), estimation::ResidualsCsv(r));
  dir.Commit();
  if (opts.quiet) return;
  int trajectories = 0;
  for (const estimation::ImpactWindow& w : r.windows) trajectories += w.linked ? 0 : 1;
  fmt::print("{} windows in {} continuous trajector{}, {} poses fitted; sigma {:.3g} m, "
             "{:.3g} rad ({})\n",
             r.windows.size(), trajectories, trajectories == 1 ? "y" : "ies",
             r.residuals.size(), r.sigma_position, r.sigma_angle, r.sigma_source);
  fmt::print("{}", table);
  for (const std::string& note : r.notes) fmt::print("note: {}\n", note);
  fmt::print("{} in {} iterations, {:.2f} s; results in {}/\n",
             r.converged ? "converged" : "NOT converged", r.iterations, r.wall_time,
             out.string());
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
  cmd->add_option("--sigma-angle", opts->fit.sigma_angle,
                  "Target attitude noise [rad] (default: sidecar, else measured)")
      ->check(Positive());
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
  cmd->add_option("--max-iterations", opts->fit.max_iterations)
      ->check(Positive())
      ->capture_default_str();
  cmd->add_option("--out", opts->out, "Result folder (default: <log folder>/estimate)");
  cmd->add_flag("--force", opts->force, "Replace the result folder if it exists");
  cmd->add_flag("--quiet", opts->quiet, "Print nothing on success");
  cmd->footer(
      "Writes estimate.json, estimate.csv, estimate.md and residuals.csv. Exit status 2 for\n"
      "bad input or a log without any impact (nothing can be identified); a parameter the\n"
      "log cannot identify is reported by name as 'not identifiable' instead of a number.");
  cmd->callback([opts] { RunEstimate(*opts); });
}

RECAP_COMMAND(30, RegisterEstimate);

}  // namespace recap::cli
