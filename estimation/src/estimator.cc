// Estimate(): the top level that composes the estimator's parts (estimator_parts.h lists
// them): the model's constants and held values, the impact windows, the starts and their
// fits, then the answer's residuals, uncertainty, minima and profile intervals.
#include "recap/estimation/estimator.h"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "estimator_parts.h"

namespace recap::estimation {
namespace {

using namespace internal;

// The fit's constants before the first solve and the values of the parameters held fixed.
struct ResolvedModel {
  WindowConstants constants;  // geometry, regularization, the (provisional) sigmas
  PhysicalParams held;        // the parameters not estimated
  bool measure_sigmas = false;  // sigmas unknown: measured by a first fit
  std::string sigma_source;     // "options", "sidecar" or "residuals"
};

// Geometry and sigmas from the options, else the sidecar; held values from options.fixed,
// else the sidecar's truth. Throws std::invalid_argument when one is missing.
ResolvedModel ResolveModel(const ObservationLog& log, const EstimationOptions& options,
                           const PhysicalParams& truth) {
  ResolvedModel out;
  const ObservationMeta& meta = log.meta;
  WindowConstants& c = out.constants;
  c.target_radius = std::isfinite(options.target_radius) ? options.target_radius
                                                         : meta.target_radius;
  for (int k = 0; k < kArms; ++k) {
    c.tip_radius[k] =
        std::isfinite(options.tip_radius[k]) ? options.tip_radius[k] : meta.tip_radius[k];
  }
  if (!(c.target_radius > 0.0) || !(c.tip_radius[0] > 0.0) || !(c.tip_radius[1] > 0.0)) {
    throw std::invalid_argument(
        "the contact geometry is unknown: give the target radius and the tip radius (the "
        "sidecar observations.json or --target-radius and --tip-radius)");
  }
  if (log.samples.size() < 8) throw std::invalid_argument("the log has fewer than 8 samples");
  // Values of the parameters held fixed.
  PhysicalParams& held = out.held;
  for (int i = 0; i < kNumParameters; ++i) {
    const Parameter p = static_cast<Parameter>(i);
    if (IsEstimated(options, p)) continue;
    double v = Get(options.fixed, p);
    if (!std::isfinite(v)) v = Get(truth, p);
    if (!std::isfinite(v) && (p == Parameter::kStiffness || p == Parameter::kDamping)) {
      throw std::invalid_argument(fmt::format(
          "the contact {} is neither estimated nor known: give --{} or estimate it",
          ParameterName(p), ParameterName(p)));
    }
    Ref(held, p) = v;
  }
  c.regularization = std::isfinite(options.fixed.regularization) ? options.fixed.regularization
                     : std::isfinite(truth.regularization)       ? truth.regularization
                                                                 : 1e-4;
  held.regularization = c.regularization;

  // Noise sigmas: given, recorded, or measured by a first fit.
  if (std::isfinite(options.sigma_position) && std::isfinite(options.sigma_angle)) {
    c.sigma_position = options.sigma_position;
    c.sigma_angle = options.sigma_angle;
    out.sigma_source = "options";
  } else if (meta.noise_position > 0.0 && meta.noise_angle > 0.0) {
    c.sigma_position = meta.noise_position;
    c.sigma_angle = meta.noise_angle;
    out.sigma_source = "sidecar";
  } else {
    // Provisional weights (1 mm ~ 1 mrad) until the residuals tell.
    c.sigma_position = 1e-3;
    c.sigma_angle = 1e-3;
    out.measure_sigmas = true;
    out.sigma_source = "residuals";
  }
  return out;
}

// The continuity defects at the solution, in sigma units (a check that the windows join).
void SetContinuityDefects(const Fit& answer, const WindowConstants& c,
                          std::vector<ImpactWindow>& windows_out) {
  const std::array<double, kNumParameters>& theta = answer.theta;
  const std::vector<std::array<double, 6>>& states = answer.states;
  const auto& windows = answer.tiling->windows;
  const auto& spans = answer.tiling->spans;
  for (size_t w = 0; w < windows.size(); ++w) {
    if (!spans[w].linked) continue;
    const WindowResidual residual{&windows[w], c};
    std::vector<double> r(residual.NumResiduals());
    std::vector<const double*> blocks{states[w].data(), &theta[0], &theta[1], &theta[2],
                                      &theta[3], &theta[4], states[w + 1].data()};
    LinkedWindowCost(residual).Evaluate(blocks.data(), r.data(), nullptr);
    double largest = 0.0;
    for (int i = 0; i < 6; ++i) {
      largest = std::max(largest, std::abs(r[r.size() - 6 + i]) * kContinuityTolerance);
    }
    windows_out[w].defect = largest;
  }
}

Outcome OutcomeOf(bool converged, const std::vector<ParameterEstimate>& parameters) {
  if (!converged) return Outcome::kNotConverged;
  const bool all = std::all_of(parameters.begin(), parameters.end(),
                               [](const ParameterEstimate& e) { return e.identifiable; });
  return all ? Outcome::kEstimated : Outcome::kNotIdentifiable;
}

}  // namespace

EstimationResult Estimate(const ObservationLog& log, const EstimationOptions& options) {
  ValidateOptions(options);
  const auto wall_start = std::chrono::steady_clock::now();
  EstimationResult result;
  const PhysicalParams truth = log.meta.truth.value_or(PhysicalParams{});
  const ResolvedModel model = ResolveModel(log, options, truth);
  const WindowConstants& c = model.constants;
  const PhysicalParams& held = model.held;
  result.held = held;
  result.sigma_source = model.sigma_source;

  const double margin = std::isfinite(options.window_margin)
                            ? options.window_margin
                            : 2e-3 + 3.0 * (model.measure_sigmas ? 0.0 : c.sigma_position);
  const LogView view(log, margin);
  std::unique_ptr<Tiling> tiling = MakeTiling(view, c, options, options.max_window);
  if (tiling->spans.empty()) {
    throw NotIdentifiable(fmt::format(
        "no impact in the log: the target never touches a tip (observed gap r_t + r_e - "
        "|p_t - p_e| never positive), so {} cannot be identified",
        JoinNames(options.estimate)));
  }
  double deepest = -INFINITY;
  for (const ImpactWindow& iw : tiling->info) deepest = std::max(deepest, iw.max_gap);
  if (!model.measure_sigmas && deepest < 3.0 * c.sigma_position) {
    result.notes.push_back(fmt::format(
        "the impacts are hardly visible in the poses: the deepest observed penetration, "
        "{:.3g} mm, is below 3 position sigmas ({:.3g} mm), so the starting mass (from the "
        "observed penetrations) and every estimate rest on little information",
        1e3 * deepest, 3e3 * c.sigma_position));
  }

  const PhysicalParams start = DefaultStart(view, c, options, held);
  result.start = start;
  const WindowFitter fitter(options, held);
  const int threads =
      options.threads > 0 ? options.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const Multistart ms =
      FitStarts(fitter, view, options, std::move(tiling), DesignedStarts(start, c, options, held),
                c, model.measure_sigmas, threads);
  const std::vector<Fit>& fits = ms.fits;
  const WindowConstants& measured = ms.constants;  // c with the sigmas the fits used
  const WindowConstants& fc = ms.fit_constants;
  for (const SystematicResidual& m : ms.misfit) {
    result.warnings.push_back(fmt::format(
        "the residuals of {:.2f}-{:.2f} s are not noise (a mean of {:.1f} sds): the fitted "
        "trajectory misses the poses there, as when the model misses or makes a light contact; "
        "the fit may be in a wrong local minimum and its intervals do not hold",
        m.from, m.to, m.z));
  }
  for (const Fit& f : fits) result.iterations += f.iterations;
  const ceres::Solver::Summary summary = fits[ms.best].summary;
  result.initial_cost = fits[0].initial_cost;

  // The answer, and its problem for the covariance.
  Fit answer;
  answer.tiling = fits[ms.best].tiling;
  answer.theta = fits[ms.best].theta;
  answer.states = fits[ms.best].states;
  auto problem = fitter.Build(fc, true, answer);
  result.windows = answer.tiling->info;
  result.max_window = answer.tiling->max_window;
  result.residuals = PoseResiduals(measured, answer);
  SetContinuityDefects(answer, measured, result.windows);
  result.final_cost = summary.final_cost;
  result.converged = fits[ms.best].converged;
  result.solver_report = summary.BriefReport();
  result.sigma_position = measured.sigma_position;
  result.sigma_angle = measured.sigma_angle;
  result.num_residuals = summary.num_residuals;
  const double dof = std::max(1, summary.num_residuals - summary.num_effective_parameters);
  result.reduced_chi2 = 2.0 * summary.final_cost / dof;

  // Uncertainty of the estimated physical parameters.
  const ParameterCovariance covariance = AnswerCovariance(problem.get(), answer, options);
  result.notes.insert(result.notes.end(), covariance.notes.begin(), covariance.notes.end());
  result.parameters =
      ParameterEstimates(answer, covariance, options, truth, result.converged, result.notes);
  if (!result.converged) {
    result.notes.push_back(fmt::format(
        "the fit did not converge from any of the {} start{} ({} iterations in all; the "
        "lowest stopped with {}): no parameter is reported; rerun with more --max-iterations "
        "or other starting values (--start-mass, --start-inertia, --start-friction)",
        fits.size(), fits.size() == 1 ? "" : "s", result.iterations,
        ceres::TerminationTypeToString(summary.termination_type)));
  }
  result.correlation = Correlation(result.parameters, covariance);

  StartsAndMinima minima = DistinctMinima(ms, fitter, options, covariance.cov, covariance.have);
  result.starts = std::move(minima.starts);
  result.minima = std::move(minima.minima);
  result.warnings.insert(result.warnings.end(), minima.warnings.begin(), minima.warnings.end());

  const std::vector<std::string> profile_warnings = ProfileIntervals(
      fitter, fc, answer, summary.final_cost, covariance.cov,
      options.profile && result.converged && covariance.have, options, threads,
      result.parameters);
  result.warnings.insert(result.warnings.end(), profile_warnings.begin(),
                         profile_warnings.end());

  result.combinations = DeterminedCombinations(result.parameters, result.correlation);
  result.outcome = OutcomeOf(result.converged, result.parameters);
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace recap::estimation
