// The model that the estimator fits over one window of the log: the target alone, a free disc
// pushed by the logged tips through the contact law of dynamics/contact.h (MODEL.md 4),
// integrated with a fixed-step RK4 that is templated on the scalar so that Ceres
// differentiates it with Jets.
//
//   TipTrack track(log, arm);                      // C1 cubic Hermite through the samples
//   WindowData w = MakeWindowData(log, tracks, first, last, max_step);
//   WindowResidual r{&w, constants};
//   r(state6, log_m, log_I, mu, log_K, log_C, residuals);   // 3 per sample of the window
//
// Windows that tile a log are chained (multiple shooting with continuity): a window made
// with link = last + 1 also integrates on to the next window's first sample, and
// LinkedWindowCost appends the defect (end state - next window's state) / tolerance, so that
// at the solution the windows form one continuous trajectory and the free flight on either
// side of an impact pins both its before and after velocities down.
//
// Unknowns: the window's initial target state [x, y, theta, vx, vy, omega] and the
// physical parameters as log m_t, log I_t, mu, log K_n, log C_n (logs keep them positive
// and put accelerations F/m, tau/I on a uniform relative scale). The contact is on while
// the predicted penetration delta > 0 and then f_n = max(0, K delta + C delta_dot).
//
// The robust loss acts per observed pose (one motion-capture frame), not per window: a
// window is one Ceres residual block, and ceres::LossFunction would down-weight the whole
// window. Each pose residual r (3 values, in sigma units) is therefore returned as
// r sqrt(rho(|r|^2) / |r|^2), whose squared norm is rho(|r|^2): the same objective as a
// per-frame loss, and smooth (rho(s) / s -> 1 as s -> 0).
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>
#include <ceres/jet.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <vector>

#include "recap/dynamics/contact.h"
#include "recap/estimation/observations.h"

namespace recap::estimation {

enum class LossKind { kNone, kHuber, kCauchy };

// Position, velocity, angle and angular rate of one tip at one time.
struct TipState {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
  double angle = 0.0;
  double rate = 0.0;
};

// C1 piecewise cubic Hermite interpolant of one arm's logged tip centre and last-link
// angle. The slopes are the logged velocities when the log has them, otherwise the
// three-point (second-order, non-uniform) finite difference of the samples.
class TipTrack {
 public:
  TipTrack(const ObservationLog& log, int arm);
  TipState At(double t) const;

 private:
  std::vector<double> t_;
  std::vector<Eigen::Vector3d> value_, slope_;  // x, y, angle and their rates
};

struct WindowData {
  int first = 0, last = 0;  // sample indices, inclusive
  std::vector<double> times;
  std::vector<Eigen::Vector3d> observed;  // x, y, theta (unwrapped)
  std::vector<int> substeps;              // RK4 steps between consecutive samples
  // Tip states at every RK4 stage time: for global step s, entries 2s (start), 2s+1
  // (midpoint) and 2s+2 (end, the next step's start).
  std::vector<std::array<TipState, kArms>> tips;
  // A linked window integrates on over [times.back(), link_time] in link_substeps steps
  // (their tip states follow the samples' in `tips`); 0: not linked.
  double link_time = 0.0;
  int link_substeps = 0;
  double max_step = 5e-3;  // [s] the RK4 step bound the window was made with
};

struct WindowConstants {
  double target_radius = 0.0;
  std::array<double, kArms> tip_radius{0.0, 0.0};
  double regularization = 1e-4;
  double sigma_position = 1e-3;  // [m]
  double sigma_angle = 1e-2;     // [rad]
  LossKind loss = LossKind::kNone;
  double loss_scale = 3.0;       // in sigma units of a pose residual's norm
  // Continuity tolerance of linked windows in sigmas (kContinuityTolerance at the solution;
  // the estimator starts looser, see estimator.h).
  double continuity_tolerance = 1e-3;
};

// Samples first..last; link >= 0 (the next window's first sample, last + 1) adds the link
// interval up to that sample's time.
WindowData MakeWindowData(const ObservationLog& log, const std::array<TipTrack, kArms>& tracks,
                          int first, int last, double max_step, int link = -1);

inline double ValueOf(double x) { return x; }
template <typename T, int N>
double ValueOf(const ceres::Jet<T, N>& x) {
  return ValueOf(x.a);
}

template <typename T>
using State6 = Eigen::Matrix<T, 6, 1>;

// Whether the target centred at (x, y) overlaps arm k's tip (the contact is active).
inline bool Overlaps(double x, double y, const TipState& tip, int k, const WindowConstants& c) {
  const double gap_value = c.target_radius + c.tip_radius[k] -
                           std::hypot(x - tip.position.x(), y - tip.position.y());
  return gap_value > 0.0;
}

// d/dt [x, y, theta, vx, vy, omega] of the target under the tips' contact forces.
template <typename T>
State6<T> TargetDerivative(const State6<T>& y, const std::array<TipState, kArms>& tips,
                           const dynamics::ContactParams<T>& contact, const T& inv_mass,
                           const T& inv_inertia, const WindowConstants& c) {
  using dynamics::Vec2;
  const Vec2<T> p_t(y(0), y(1)), v_t(y(3), y(4));
  Vec2<T> force = Vec2<T>::Zero();
  T torque(0);
  for (int k = 0; k < kArms; ++k) {
    const TipState& tip = tips[k];
    if (!Overlaps(ValueOf(y(0)), ValueOf(y(1)), tip, k, c)) continue;
    const auto f = dynamics::ComputeContactForce<T, double>(
        contact, c.target_radius, c.tip_radius[k], p_t, v_t, y(5), tip.position, tip.velocity,
        tip.rate, true);
    force += f.force;
    torque += f.target_torque;
  }
  State6<T> d;
  d << y(3), y(4), y(5), force.x() * inv_mass, force.y() * inv_mass, torque * inv_inertia;
  return d;
}

template <typename T>
T RobustFactor(const T& s, const WindowConstants& c) {
  using std::log;
  using std::sqrt;
  const double a2 = c.loss_scale * c.loss_scale;
  switch (c.loss) {
    case LossKind::kNone:
      return T(1);
    case LossKind::kHuber:  // rho(s) = s for s <= a^2, 2 a sqrt(s) - a^2 beyond
      if (ValueOf(s) <= a2) return T(1);
      return sqrt((T(2.0 * c.loss_scale) * sqrt(s) - T(a2)) / s);
    case LossKind::kCauchy:  // rho(s) = a^2 log(1 + s / a^2)
      if (ValueOf(s) < 1e-12) return T(1);
      return sqrt(T(a2) * log(T(1) + s / T(a2)) / s);
  }
  return T(1);
}

// Continuity tolerance of a linked window's end state, relative to the pose noise: a defect
// of kContinuityTolerance sigma (position, attitude; and per second for the rates) costs as
// much as a pose residual of one sigma, so the windows join to far below the noise.
inline constexpr double kContinuityTolerance = 1e-3;

struct WindowResidual {
  const WindowData* window;
  WindowConstants constants;
  bool continuity = true;  // false: the poses alone, also for a linked window

  bool EmitsEndState() const { return continuity && window->link_substeps > 0; }
  int NumSamples() const { return static_cast<int>(window->times.size()); }
  // 3 per sample, and for a linked window 6 more: its end state over the continuity
  // tolerance (LinkedWindowCost subtracts the next window's state from them).
  int NumResiduals() const { return 3 * NumSamples() + (EmitsEndState() ? 6 : 0); }

  // The weights 1 / tolerance of the six state components [1/m, 1/m, 1/rad, s/m, s/m, s/rad].
  Eigen::Matrix<double, 6, 1> ContinuityWeights() const {
    const double p = 1.0 / (constants.continuity_tolerance * constants.sigma_position);
    const double a = 1.0 / (constants.continuity_tolerance * constants.sigma_angle);
    return (Eigen::Matrix<double, 6, 1>() << p, p, a, p, p, a).finished();
  }

  template <typename T>
  bool operator()(const T* state, const T* log_mass, const T* log_inertia, const T* friction,
                  const T* log_stiffness, const T* log_damping, T* residuals) const {
    using std::exp;
    dynamics::ContactParams<T> contact;
    contact.law = dynamics::NormalLaw::kSpringDamper;
    contact.stiffness = exp(log_stiffness[0]);
    contact.damping = exp(log_damping[0]);
    contact.friction = friction[0];
    contact.regularization = T(constants.regularization);
    // Half the RK4 step: a stage that the onset just crosses sees a force near zero rather
    // than C delta_dot, so the fitted motion is continuous in the parameters (a jump there
    // made cost cliffs that stopped Levenberg-Marquardt), at an impulse error of about
    // C delta_dot h / 4, the order of the fixed step's own error at the onset.
    contact.damping_onset_time = 0.5 * window->max_step;
    const T inv_mass = exp(-log_mass[0]), inv_inertia = exp(-log_inertia[0]);
    State6<T> y;
    for (int i = 0; i < 6; ++i) y(i) = state[i];
    const WindowData& w = *window;
    int stage = 0;
    // Whether RK4's stages from the current y over h meet no tip: in free flight they sit at
    // p, p + h/2 v (twice) and p + h v, each as TargetDerivative would see it.
    auto free_step = [&](double h, const std::array<TipState, kArms>& t0,
                         const std::array<TipState, kArms>& tm,
                         const std::array<TipState, kArms>& t1) {
      const double x = ValueOf(y(0)), yy = ValueOf(y(1)), vx = ValueOf(y(3)), vy = ValueOf(y(4));
      const double xm = x + (h / 2) * vx, ym = yy + (h / 2) * vy;
      const double x1 = x + h * vx, y1 = yy + h * vy;
      for (int k = 0; k < kArms; ++k) {
        if (Overlaps(x, yy, t0[k], k, constants) || Overlaps(xm, ym, tm[k], k, constants) ||
            Overlaps(x1, y1, t1[k], k, constants)) {
          return false;
        }
      }
      return true;
    };
    auto advance = [&](double dt, int steps) {
      const double h = dt / steps;
      for (int s = 0; s < steps; ++s, stage += 2) {
        const auto& t0 = w.tips[stage];
        const auto& tm = w.tips[stage + 1];
        const auto& t1 = w.tips[stage + 2];
        if (free_step(h, t0, tm, t1)) {
          // No contact at any of RK4's stages: the target flies at constant velocity, which
          // RK4 integrates exactly. Most of a window is free flight, and this is a tenth of
          // the four stages' arithmetic in Jets.
          y.template head<3>() += T(h) * y.template tail<3>();
          continue;
        }
        const State6<T> k1 = TargetDerivative(y, t0, contact, inv_mass, inv_inertia, constants);
        const State6<T> k2 = TargetDerivative<T>(y + T(h / 2) * k1, tm, contact, inv_mass,
                                                 inv_inertia, constants);
        const State6<T> k3 = TargetDerivative<T>(y + T(h / 2) * k2, tm, contact, inv_mass,
                                                 inv_inertia, constants);
        const State6<T> k4 =
            TargetDerivative<T>(y + T(h) * k3, t1, contact, inv_mass, inv_inertia, constants);
        y += T(h / 6) * (k1 + T(2) * k2 + T(2) * k3 + k4);
      }
    };
    for (size_t j = 0; j < w.times.size(); ++j) {
      if (j > 0) advance(w.times[j] - w.times[j - 1], w.substeps[j - 1]);
      const Eigen::Vector3d& o = w.observed[j];
      T r[3];
      r[0] = (y(0) - o.x()) / constants.sigma_position;
      r[1] = (y(1) - o.y()) / constants.sigma_position;
      // Compare attitudes modulo 2 pi: the shift is a constant, so derivatives are unchanged.
      const double turns = std::round((ValueOf(y(2)) - o.z()) / (2.0 * M_PI));
      r[2] = (y(2) - o.z() - 2.0 * M_PI * turns) / constants.sigma_angle;
      const T factor = RobustFactor(T(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), constants);
      for (int i = 0; i < 3; ++i) residuals[3 * j + i] = r[i] * factor;
    }
    if (EmitsEndState()) {
      advance(w.link_time - w.times.back(), w.link_substeps);
      const Eigen::Matrix<double, 6, 1> weight = ContinuityWeights();
      T* tail = residuals + 3 * w.times.size();
      for (int i = 0; i < 6; ++i) tail[i] = y(i) * weight(i);
    }
    return true;
  }
};

// A linked window's cost: its pose residuals and the continuity defect to the next window,
// (end state - next state) / tolerance. Parameter blocks: the window's state (6), log m,
// log I, mu, log K, log C (1 each) and the next window's state (6). The window is
// differentiated with Jets of its own 11 unknowns only; the defect is linear in the next
// state (Jacobian -diag(weights)), so carrying 6 more Jet components through the whole
// integration would be wasted.
class LinkedWindowCost : public ceres::CostFunction {
 public:
  explicit LinkedWindowCost(const WindowResidual& residual);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  WindowResidual residual_;
  ceres::AutoDiffCostFunction<WindowResidual, ceres::DYNAMIC, 6, 1, 1, 1, 1, 1> window_;
  Eigen::Matrix<double, 6, 1> weight_;
};

}  // namespace recap::estimation
