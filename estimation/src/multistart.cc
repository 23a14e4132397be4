// Every start fitted: the designed starts in parallel (after a first fit that measures the
// sigmas when they are unknown), refits on other window lengths when the answer's residuals
// are not noise, the answer (the lowest converged fit) and the distinct minima reached.
#include <fmt/core.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "estimator_parts.h"

namespace recap::estimation::internal {
namespace {

// With unknown sigmas a first fit from the default start, without the robust loss,
// measures them; every start is then fitted with them (the weights between position
// and attitude, the loss scale, the continuity tolerance and the covariance all need
// the right sigmas, and the starts' costs must be comparable). Sets the sigmas of c and fc
// and returns the first start's fit, its final solve with fc.
Fit FitMeasuringSigmas(const WindowFitter& fitter, const PhysicalParams& start,
                       const Tiling& tiling, const EstimationOptions& options,
                       WindowConstants& c, WindowConstants& fc) {
  Fit f = fitter.MakeFit(start, &tiling);
  WindowConstants plain = c;
  plain.loss = LossKind::kNone;
  fitter.FitFromStart(plain, f, true);
  const double first_initial_cost = f.initial_cost;
  double sp = 0, sa = 0;
  const std::vector<PoseResidual> r = PoseResiduals(plain, f);
  const double n = static_cast<double>(r.size());
  for (const PoseResidual& e : r) {
    sp += e.x * e.x + e.y * e.y;
    sa += e.theta * e.theta;
  }
  // Share the fitted unknowns' dof out evenly: 6 per continuous trajectory (a span).
  int trajectories = 0;
  for (const WindowSpan& span : tiling.spans) trajectories += span.linked ? 0 : 1;
  const double dof = std::max(
      1.0, 3.0 * n - 6.0 * trajectories - static_cast<double>(options.estimate.size()));
  const double scale = 3.0 * n / dof;
  c.sigma_position = std::max(1e-9, c.sigma_position * std::sqrt(scale * sp / (2.0 * n)));
  c.sigma_angle = std::max(1e-9, c.sigma_angle * std::sqrt(scale * sa / n));
  fc.sigma_position = c.sigma_position;
  fc.sigma_angle = c.sigma_angle;
  auto problem = fitter.Build(fc, true, f);
  fitter.Solve(problem.get(), f);
  f.initial_cost = first_initial_cost;
  f.converged = f.summary.termination_type == ceres::CONVERGENCE;
  return f;
}

// The answer: the lowest converged minimum (else the lowest cost, reported as such).
int LowestFit(const std::vector<Fit>& fits) {
  int best = -1;
  for (int k = 0; k < static_cast<int>(fits.size()); ++k) {
    const bool better =
        best < 0 || (fits[k].converged && !fits[best].converged) ||
        (fits[k].converged == fits[best].converged &&
         fits[k].summary.final_cost < fits[best].summary.final_cost);
    if (better) best = k;
  }
  return best;
}

}  // namespace

Multistart FitStarts(const WindowFitter& fitter, const LogView& view,
                     const EstimationOptions& options, std::unique_ptr<Tiling> first,
                     std::vector<PhysicalParams> start_points, const WindowConstants& c,
                     bool measure_sigmas, int threads) {
  Multistart ms;
  ms.tilings.push_back(std::move(first));
  ms.start_points = std::move(start_points);
  ms.constants = c;
  ms.fit_constants = c;  // the constants of the final solves
  ms.fit_constants.loss = options.loss;
  ms.fit_constants.loss_scale = options.loss_scale;
  const WindowConstants& fc = ms.fit_constants;
  std::vector<Fit>& fits = ms.fits;
  const auto& tilings = ms.tilings;
  const auto& starts = ms.start_points;
  fits.resize(starts.size());
  int first_parallel = 0;
  if (measure_sigmas) {
    fits[0] = FitMeasuringSigmas(fitter, starts[0], *tilings[0], options, ms.constants,
                                 ms.fit_constants);
    first_parallel = 1;
  }
  ParallelFor(static_cast<int>(fits.size()) - first_parallel, threads, [&](int k) {
    Fit& f = fits[first_parallel + k];
    f = fitter.MakeFit(starts[first_parallel + k], tilings[0].get());
    fitter.FitFromStart(fc, f, true);
  });
  int best = LowestFit(fits);
  std::vector<SystematicResidual> misfit =
      fits[best].converged ? SystematicResiduals(fc, fits[best])
                           : std::vector<SystematicResidual>{};
  if ((!misfit.empty() || !fits[best].converged) && tilings[0]->linked) {
    // (Also when no start converged: another tiling is another path to the minimum.)
    // Contacts switch on and off: a trajectory that misses a light touch gets no gradient
    // towards it, and Levenberg-Marquardt settles in that branch (the seed-104 log of
    // docs/estimation.md). Other window lengths cut the log elsewhere, and their unlinked
    // first solves put the touch back in or leave it out anew: refit from the default start
    // with each, keep the lowest.
    const size_t first_retry = fits.size();
    for (double f : {2.0 / 3.0, 0.5, 4.0 / 3.0}) {
      ms.tilings.push_back(MakeTiling(view, c, options, f * options.max_window));
      ms.start_points.push_back(ms.start_points[0]);
      fits.emplace_back();
    }
    ParallelFor(static_cast<int>(fits.size() - first_retry), threads, [&](int k) {
      Fit& f = fits[first_retry + k];
      f = fitter.MakeFit(starts[first_retry + k], tilings[1 + k].get());
      fitter.FitFromStart(fc, f, true);
    });
    best = LowestFit(fits);
    misfit = fits[best].converged ? SystematicResiduals(fc, fits[best])
                                  : std::vector<SystematicResidual>{};
  }
  ms.best = best;
  ms.misfit = std::move(misfit);
  return ms;
}

StartsAndMinima DistinctMinima(const Multistart& ms, const WindowFitter& fitter,
                               const EstimationOptions& options, const Eigen::MatrixXd& cov,
                               bool have_covariance) {
  const std::vector<Fit>& fits = ms.fits;
  const int ne = static_cast<int>(options.estimate.size());
  StartsAndMinima out;
  // Every start, and the distinct minima the converged ones reached: the same minimum when
  // every estimated parameter agrees within a tenth of its sd (1e-4 in the log coordinates
  // when there is no sd) and the chi-squares within 0.1.
  std::vector<int> order(fits.size());
  for (size_t k = 0; k < fits.size(); ++k) order[k] = static_cast<int>(k);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return fits[x].summary.final_cost < fits[y].summary.final_cost;
  });
  out.starts.resize(fits.size());
  std::vector<int> representative;  // a fit per minimum
  Eigen::MatrixXd inverse_cov = Eigen::MatrixXd::Constant(ne, ne, NAN);
  if (have_covariance && cov.allFinite()) {
    Eigen::FullPivLU<Eigen::MatrixXd> lu(cov);
    if (lu.isInvertible()) inverse_cov = lu.inverse();
  }
  for (int k : order) {
    const Fit& f = fits[k];
    StartRecord& rec = out.starts[k];
    for (Parameter p : options.estimate) Ref(rec.start, p) = Get(ms.start_points[k], p);
    rec.max_window = f.tiling->max_window;
    rec.converged = f.converged;
    rec.final_cost = f.summary.final_cost;
    rec.iterations = f.iterations;
    if (!f.converged) continue;
    int found = -1;
    for (size_t m = 0; m < representative.size() && found < 0; ++m) {
      const Fit& g = fits[representative[m]];
      const double dchi2 = std::abs(2.0 * (f.summary.final_cost - g.summary.final_cost));
      bool same = dchi2 < 0.1;
      for (int a = 0; a < ne && same; ++a) {
        const int i = static_cast<int>(options.estimate[a]);
        const double sd = std::sqrt(std::max(0.0, cov(a, a)));
        const double tol = std::isfinite(sd) && sd > 0 ? std::max(0.1 * sd, 1e-6) : 1e-4;
        same = std::abs(f.theta[i] - g.theta[i]) < tol;
      }
      if (!same && inverse_cov.allFinite()) {
        // Points of one quadratic bowl: within 3 sds of each other (Mahalanobis, with the
        // answer's covariance) and no higher than the bowl puts them. Along the I_t-mu
        // valley, fits from other tilings stop a fraction of an sd apart at chi-square
        // differences below 1; a separate minimum lies far off, or far too high.
        Eigen::VectorXd d(ne);
        for (int a = 0; a < ne; ++a) {
          const int i = static_cast<int>(options.estimate[a]);
          d(a) = f.theta[i] - g.theta[i];
        }
        const double d2 = d.dot(inverse_cov * d);
        same = d2 < 9.0 && dchi2 < d2 + 1.0;
      }
      if (same) found = static_cast<int>(m);
    }
    if (found < 0) {
      found = static_cast<int>(representative.size());
      representative.push_back(k);
      LocalMinimum m;
      m.cost = f.summary.final_cost;
      m.params = fitter.Physical(f.theta);
      out.minima.push_back(m);
    }
    out.minima[found].starts.push_back(k);
    rec.minimum = found;
  }
  if (!out.minima.empty()) {
    const double lowest = out.minima[0].cost;
    for (LocalMinimum& m : out.minima) m.delta_chi2 = 2.0 * (m.cost - lowest);
  }
  for (size_t m = 1; m < out.minima.size(); ++m) {
    const LocalMinimum& other = out.minima[m];
    if (!(other.delta_chi2 < kCloseMinimumChi2)) continue;
    std::string where;
    for (Parameter p : options.estimate) {
      where += fmt::format("{}{} {:.5g}", where.empty() ? "" : ", ", ParameterName(p),
                           Get(other.params, p));
    }
    out.warnings.push_back(fmt::format(
        "a second minimum only {:.2f} higher in chi-square ({}) is nearly as good as the "
        "answer: the log hardly chooses between them",
        other.delta_chi2, where));
  }
  return out;
}

}  // namespace recap::estimation::internal
