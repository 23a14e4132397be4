// One fit of one tiling: the Ceres problem over its windows (states and parameters), the
// staged solves from a start, and the pose residuals at a solution.
#include <algorithm>
#include <cmath>

#include "estimator_parts.h"

namespace recap::estimation::internal {

WindowFitter::WindowFitter(const EstimationOptions& options, const PhysicalParams& held)
    : options_(options), held_(held) {
  solver_.linear_solver_type = ceres::DENSE_SCHUR;
  solver_.max_num_iterations = options.max_iterations;
  solver_.function_tolerance = 1e-12;
  solver_.parameter_tolerance = 1e-12;
  solver_.gradient_tolerance = 1e-14;
  solver_.num_threads = 1;
  solver_.logging_type = ceres::SILENT;
}

std::array<double, kNumParameters> WindowFitter::ToTheta(const PhysicalParams& from) const {
  std::array<double, kNumParameters> th{};
  for (int i = 0; i < kNumParameters; ++i) {
    const Parameter p = static_cast<Parameter>(i);
    const double v = IsEstimated(options_, p) ? Get(from, p) : Get(held_, p);
    th[i] = IsLogParameter(p) ? std::log(std::max(v, 1e-300)) : v;
  }
  return th;
}

PhysicalParams WindowFitter::Physical(const std::array<double, kNumParameters>& th) const {
  PhysicalParams out;
  for (Parameter p : options_.estimate) {
    const int i = static_cast<int>(p);
    Ref(out, p) = IsLogParameter(p) ? std::exp(th[i]) : th[i];
  }
  return out;
}

Fit WindowFitter::MakeFit(const PhysicalParams& from, const Tiling* tiling) const {
  Fit f;
  f.tiling = tiling;
  f.theta = ToTheta(from);
  f.states = tiling->guessed_states;
  return f;
}

std::unique_ptr<ceres::Problem> WindowFitter::Build(const WindowConstants& wc, bool linked,
                                                    Fit& f) const {
  const auto& windows = f.tiling->windows;
  const auto& spans = f.tiling->spans;
  auto problem = std::make_unique<ceres::Problem>();
  auto& theta = f.theta;
  for (int i = 0; i < kNumParameters; ++i) problem->AddParameterBlock(&theta[i], 1);
  for (size_t w = 0; w < windows.size(); ++w) {
    WindowResidual residual{&windows[w], wc};
    if (linked && spans[w].linked) {
      problem->AddResidualBlock(new LinkedWindowCost(residual), nullptr,
                                {f.states[w].data(), &theta[0], &theta[1], &theta[2],
                                 &theta[3], &theta[4], f.states[w + 1].data()});
    } else {
      residual.continuity = false;
      auto* functor = new WindowResidual(residual);
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<WindowResidual, ceres::DYNAMIC, 6, 1, 1, 1, 1, 1>(
              functor, functor->NumResiduals()),
          nullptr, f.states[w].data(), &theta[0], &theta[1], &theta[2], &theta[3],
          &theta[4]);
    }
  }
  for (int i = 0; i < kNumParameters; ++i) {
    if (!IsEstimated(options_, static_cast<Parameter>(i))) {
      problem->SetParameterBlockConstant(&theta[i]);
    }
  }
  if (IsEstimated(options_, Parameter::kFriction)) {
    problem->SetParameterLowerBound(&theta[2], 0, 0.0);
  }
  return problem;
}

void WindowFitter::Solve(ceres::Problem* problem, Fit& f) const {
  ceres::Solve(solver_, problem, &f.summary);
  f.iterations += static_cast<int>(f.summary.iterations.size()) - 1;
}

// From a start: the window states alone, each window on its own, with the parameters at
// their start (from states guessed off noisy poses, a joint first step tends to trade
// mass for state errors and slide into the light-target local minimum); then everything,
// the windows still unlinked, so that each window's state is free to follow its own poses
// while the parameters find their basin (linked from mu 0.3, the one long trajectory can
// settle in a wrong minimum: on the noise-free paper log I_t +63 %, mu +63 %, with the
// right mu / I_t; without links the final solve is this one); then everything linked.
void WindowFitter::FitFromStart(const WindowConstants& wc, Fit& f, bool final_solve) const {
  auto problem = Build(wc, false, f);
  for (Parameter p : options_.estimate) {
    problem->SetParameterBlockConstant(&f.theta[static_cast<int>(p)]);
  }
  Solve(problem.get(), f);
  if (f.tiling->linked) {
    for (Parameter p : options_.estimate) {
      problem->SetParameterBlockVariable(&f.theta[static_cast<int>(p)]);
    }
    Solve(problem.get(), f);
  }
  if (!final_solve) return;
  problem = Build(wc, true, f);
  Solve(problem.get(), f);
  f.initial_cost = f.summary.initial_cost;
  f.converged = f.summary.termination_type == ceres::CONVERGENCE;
}

std::vector<PoseResidual> PoseResiduals(const WindowConstants& wc, const Fit& f) {
  const auto& windows = f.tiling->windows;
  WindowConstants plain = wc;
  plain.loss = LossKind::kNone;
  std::vector<PoseResidual> out;
  for (size_t w = 0; w < windows.size(); ++w) {
    WindowResidual residual{&windows[w], plain};
    residual.continuity = false;
    std::vector<double> r(residual.NumResiduals());
    const auto& th = f.theta;
    residual(f.states[w].data(), &th[0], &th[1], &th[2], &th[3], &th[4], r.data());
    for (size_t j = 0; j < windows[w].times.size(); ++j) {
      out.push_back(
          {windows[w].times[j], static_cast<int>(w), r[3 * j], r[3 * j + 1], r[3 * j + 2]});
    }
  }
  return out;
}

// Residuals that are not noise: the mean of each half window's pose residuals per channel
// (clipped at 3 sigma, so that an outlier does not count), in units of its own sd. A
// trajectory in a wrong branch (a light contact that the model misses, or makes) is off
// by tenths of a sigma for seconds: z of 5-15; noise gives |z| < 4.5 but once in 10^5.
std::vector<SystematicResidual> SystematicResiduals(const WindowConstants& wc, const Fit& f) {
  std::vector<SystematicResidual> found;
  const std::vector<PoseResidual> r = PoseResiduals(wc, f);
  const auto& windows = f.tiling->windows;
  size_t at = 0;
  for (size_t w = 0; w < windows.size(); ++w) {
    const size_t n = windows[w].times.size();
    for (int half = 0; half < 2; ++half) {
      const size_t from = at + (half ? n / 2 : 0), to = at + (half ? n : n / 2);
      if (to - from < 20) continue;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (size_t i = from; i < to; ++i) {
        sum += Eigen::Vector3d(r[i].x, r[i].y, r[i].theta).cwiseMax(-3.0).cwiseMin(3.0);
      }
      const Eigen::Vector3d z = sum / std::sqrt(static_cast<double>(to - from));
      const double worst = z.cwiseAbs().maxCoeff();
      if (worst > 4.5) found.push_back({r[from].t, r[to - 1].t, worst});
    }
    at += n;
  }
  return found;
}

}  // namespace recap::estimation::internal
