// Profile-likelihood intervals: for each estimated parameter and side, the value where
// the chi-square, minimized over everything else, is kProfileChi2 above the minimum.
// The signed root z = +-sqrt(delta chi2) is close to linear in the parameter (exactly so
// for a linear model), so a secant from +-1.96 sd converges in 2-4 refits.
#include <fmt/core.h>

#include <cmath>

#include "estimator_parts.h"

namespace recap::estimation::internal {

std::vector<std::string> ProfileIntervals(const WindowFitter& fitter, const WindowConstants& fc,
                                          const Fit& answer, double best_cost,
                                          const Eigen::MatrixXd& cov, bool run,
                                          const EstimationOptions& options, int threads,
                                          std::vector<ParameterEstimate>& parameters) {
  const std::array<double, kNumParameters>& theta = answer.theta;
  const std::vector<std::array<double, 6>>& states = answer.states;
  const ceres::Solver::Options& so = fitter.solver_options();
  const int ne = static_cast<int>(options.estimate.size());
  std::vector<std::string> warnings;
  struct ProfileSide {
    double bound = NAN;         // internal coordinates
    double lowest_delta = 0.0;  // < 0: the profile found a lower chi-square
    double lowest_at = NAN;
  };
  std::vector<ProfileSide> sides(2 * ne);
  if (run) {
    ParallelFor(2 * ne, threads, [&](int task) {
      const int a = task / 2;
      const double side = task % 2 ? 1.0 : -1.0;
      const ParameterEstimate& e = parameters[a];
      if (!e.identifiable || !std::isfinite(e.sd)) return;
      const int i = static_cast<int>(options.estimate[a]);
      const bool bounded = options.estimate[a] == Parameter::kFriction;
      const double x_hat = theta[i], sd = std::sqrt(cov(a, a));
      ProfileSide& out = sides[task];
      Fit f;
      f.tiling = answer.tiling;
      f.theta = theta;
      f.states = states;
      auto delta = [&](double x, bool* ok) {
        f.theta[i] = x;
        auto pp = fitter.Build(fc, true, f);
        pp->SetParameterBlockConstant(&f.theta[i]);
        ceres::Solver::Summary ps;
        ceres::Solve(so, pp.get(), &ps);
        *ok = ps.termination_type == ceres::CONVERGENCE;
        if (!*ok) {
          // Once more from the answer itself, with three times the iterations: the warm
          // start from the previous trial can sit badly after a long secant step.
          f.theta = theta;
          f.states = states;
          f.theta[i] = x;
          pp = fitter.Build(fc, true, f);
          pp->SetParameterBlockConstant(&f.theta[i]);
          ceres::Solver::Options longer = so;
          longer.max_num_iterations = 3 * so.max_num_iterations;
          ceres::Solve(longer, pp.get(), &ps);
          *ok = ps.termination_type == ceres::CONVERGENCE;
        }
        const double d = 2.0 * (ps.final_cost - best_cost);
        if (d < out.lowest_delta) {
          out.lowest_delta = d;
          out.lowest_at = x;
        }
        return d;
      };
      const double target = std::sqrt(kProfileChi2);
      double x_prev = x_hat, z_prev = 0.0;
      double x = x_hat + side * target * sd;
      for (int it = 0; it < 8; ++it) {
        if (bounded && x < 0.0) x = 0.0;
        bool ok = false;
        const double z = std::sqrt(std::max(0.0, delta(x, &ok)));
        if (!ok) return;
        if (std::abs(z - target) < 0.02 * target) {
          out.bound = x;
          return;
        }
        if (bounded && x == 0.0 && z < target) {
          out.bound = 0.0;  // even mu = 0 is inside the interval
          return;
        }
        const double slope = (z - z_prev) / (x - x_prev);
        double step = slope * side > 0.0 ? (target - z) / slope : 2.0 * (x - x_hat);
        // At most four times, at least a quarter of, the distance from the minimum.
        const double reach = std::abs(x - x_hat);
        double next = x + step;
        const double dist = (next - x_hat) * side;
        if (dist > 4.0 * reach) next = x_hat + side * 4.0 * reach;
        if (dist < 0.25 * reach) next = x_hat + side * 0.25 * reach;
        x_prev = x;
        z_prev = z;
        x = next;
      }
    });
  }
  for (int a = 0; a < ne; ++a) {
    ParameterEstimate& e = parameters[a];
    const Parameter p = options.estimate[a];
    for (int side = 0; side < 2; ++side) {
      const ProfileSide& ps = sides[2 * a + side];
      const double v = IsLogParameter(p) ? std::exp(ps.bound) : ps.bound;
      (side ? e.profile_upper : e.profile_lower) = v;
      if (ps.lowest_delta < -0.1) {
        warnings.push_back(fmt::format(
            "profiling {} found a chi-square {:.2f} below the answer's (at {} = {:.5g}): the "
            "fit had not reached its minimum; try --starts 5 or other starting values",
            ParameterName(p), -ps.lowest_delta, ParameterName(p),
            IsLogParameter(p) ? std::exp(ps.lowest_at) : ps.lowest_at));
      }
    }
    if (!options.profile || !e.identifiable || !std::isfinite(e.sd)) continue;
    const double h = 1.96 * e.sd;
    const double lo = e.value - e.profile_lower, hi = e.profile_upper - e.value;
    auto agrees = [&](double half) { return half >= 0.8 * h && half <= 1.25 * h; };
    if (!std::isfinite(e.profile_lower) || !std::isfinite(e.profile_upper)) {
      e.profile_agrees = false;
      warnings.push_back(fmt::format(
          "the profile-likelihood interval of {} could not be completed (a refit with {} "
          "held did not converge); only the covariance's sd is given",
          ParameterName(p), ParameterName(p)));
    } else if (!agrees(lo) || !agrees(hi)) {
      e.profile_agrees = false;
      warnings.push_back(fmt::format(
          "{}: the profile-likelihood 95 % interval [{:.5g}, {:.5g}] and the covariance's "
          "value +- 1.96 sd [{:.5g}, {:.5g}] disagree (half-widths {:.2f} and {:.2f} times "
          "1.96 sd): the model is not linear in {} over its uncertainty; use the profile "
          "interval",
          ParameterName(p), e.profile_lower, e.profile_upper, e.value - h, e.value + h, lo / h,
          hi / h, ParameterName(p)));
    }
  }
  return warnings;
}

}  // namespace recap::estimation::internal
