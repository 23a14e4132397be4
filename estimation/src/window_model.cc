#include "recap/estimation/window_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace recap::estimation {

TipTrack::TipTrack(const ObservationLog& log, int arm) {
  const auto& s = log.samples;
  const size_t n = s.size();
  if (n < 2) throw std::invalid_argument("an observation log needs at least two samples");
  t_.resize(n);
  value_.resize(n);
  slope_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    t_[i] = s[i].t;
    const ArmObservation& a = s[i].arms[arm];
    value_[i] = {a.tip.x(), a.tip.y(), a.angle};
  }
  for (size_t i = 0; i < n; ++i) {
    const ArmObservation& a = s[i].arms[arm];
    if (a.has_velocity) {
      slope_[i] = {a.tip_velocity.x(), a.tip_velocity.y(), a.rate};
    } else if (i == 0) {
      slope_[i] = (value_[1] - value_[0]) / (t_[1] - t_[0]);
    } else if (i == n - 1) {
      slope_[i] = (value_[i] - value_[i - 1]) / (t_[i] - t_[i - 1]);
    } else {
      // Derivative of the parabola through three samples (exact for quadratics).
      const double h0 = t_[i] - t_[i - 1], h1 = t_[i + 1] - t_[i];
      const Eigen::Vector3d d0 = (value_[i] - value_[i - 1]) / h0;
      const Eigen::Vector3d d1 = (value_[i + 1] - value_[i]) / h1;
      slope_[i] = (h1 * d0 + h0 * d1) / (h0 + h1);
    }
  }
}

TipState TipTrack::At(double t) const {
  const size_t n = t_.size();
  size_t i = std::upper_bound(t_.begin(), t_.end(), t) - t_.begin();
  i = std::clamp<size_t>(i, 1, n - 1) - 1;  // interval [t_i, t_i+1]
  const double h = t_[i + 1] - t_[i];
  const double u = std::clamp((t - t_[i]) / h, 0.0, 1.0);
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
               h11 = u3 - u2;
  const double d00 = (6 * u2 - 6 * u) / h, d10 = 3 * u2 - 4 * u + 1, d01 = (-6 * u2 + 6 * u) / h,
               d11 = 3 * u2 - 2 * u;
  const Eigen::Vector3d v = h00 * value_[i] + h10 * h * slope_[i] + h01 * value_[i + 1] +
                            h11 * h * slope_[i + 1];
  const Eigen::Vector3d dv =
      d00 * value_[i] + d10 * slope_[i] + d01 * value_[i + 1] + d11 * slope_[i + 1];
  TipState s;
  s.position = v.head<2>();
  s.angle = v.z();
  s.velocity = dv.head<2>();
  s.rate = dv.z();
  return s;
}

WindowData MakeWindowData(const ObservationLog& log, const std::array<TipTrack, kArms>& tracks,
                          int first, int last, double max_step, int link) {
  WindowData w;
  w.first = first;
  w.last = last;
  w.max_step = max_step;
  auto tips_at = [&](double t) {
    return std::array<TipState, kArms>{tracks[0].At(t), tracks[1].At(t)};
  };
  // RK4 steps over [t0, t1], no longer than max_step; their stage tips appended.
  auto add_steps = [&](double t0, double t1) {
    const double dt = t1 - t0;
    const int n = std::max(1, static_cast<int>(std::ceil(dt / max_step - 1e-9)));
    const double h = dt / n;
    for (int k = 0; k < n; ++k) {
      w.tips.push_back(tips_at(t0 + (k + 0.5) * h));
      w.tips.push_back(tips_at(k + 1 == n ? t1 : t0 + (k + 1) * h));
    }
    return n;
  };
  for (int i = first; i <= last; ++i) {
    const ObservationSample& s = log.samples[i];
    w.times.push_back(s.t);
    w.observed.push_back(s.target);
    if (i == first) {
      w.tips.push_back(tips_at(s.t));
    } else {
      w.substeps.push_back(add_steps(log.samples[i - 1].t, s.t));
    }
  }
  if (link >= 0) {
    if (link != last + 1 || link >= static_cast<int>(log.samples.size())) {
      throw std::invalid_argument("a window links only to the sample right after its last");
    }
    w.link_time = log.samples[link].t;
    w.link_substeps = add_steps(log.samples[last].t, w.link_time);
  }
  return w;
}

LinkedWindowCost::LinkedWindowCost(const WindowResidual& residual)
    : residual_(residual),
      window_(new WindowResidual(residual), residual.NumResiduals()),
      weight_(residual.ContinuityWeights()) {
  if (!residual.EmitsEndState()) {
    throw std::invalid_argument("LinkedWindowCost needs a window made with a link");
  }
  for (int size : {6, 1, 1, 1, 1, 1, 6}) mutable_parameter_block_sizes()->push_back(size);
  set_num_residuals(residual.NumResiduals());
}

bool LinkedWindowCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  double* window_jacobians[6] = {nullptr};
  if (jacobians != nullptr) {
    for (int b = 0; b < 6; ++b) window_jacobians[b] = jacobians[b];
  }
  if (!window_.Evaluate(parameters, residuals, jacobians ? window_jacobians : nullptr)) {
    return false;
  }
  const double* next = parameters[6];
  double* tail = residuals + 3 * residual_.NumSamples();
  for (int i = 0; i < 6; ++i) {
    double target = next[i];
    if (i == 2) {  // attitudes modulo 2 pi, as the pose residuals compare them
      target += 2.0 * M_PI * std::round((tail[i] / weight_(i) - next[i]) / (2.0 * M_PI));
    }
    tail[i] -= weight_(i) * target;
  }
  if (jacobians != nullptr && jacobians[6] != nullptr) {
    const int rows = num_residuals();
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>> d_next(jacobians[6],
                                                                                 rows, 6);
    d_next.setZero();
    d_next.bottomRows<6>().diagonal() = -weight_;
  }
  return true;
}

}  // namespace recap::estimation
