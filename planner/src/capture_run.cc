// A run's loop and its events: the integrator between output, control, measurement and
// dwell points, and the discrete changes at located events (MODEL.md 5-6).
#include "capture_run.h"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include "recap/dynamics/system.h"

namespace recap::planner::internal {

using dynamics::kNumArms;
using Vec = Eigen::VectorXd;

bool Run::HandleEvents(const integrators::AdvanceResult& r, bool* restart) {
  const double t = integrator_->Time();
  State();
  const auto& L = ode_.layout();
  ArmFlags force_on{false, false}, force_off{false, false}, ctl_on{false, false},
      ctl_off{false, false};
  bool escaped = false;
  bool prediction_changed = false;
  for (size_t e = 0; e < r.events.size(); ++e) {
    const int i = r.events[e];
    const bool rising = r.signs[e] > 0;
    if (i < kControllerContact0) {
      const int k = i - kForceContact0;
      if (rising && !discrete_.force_active[k]) force_on[k] = true;
      if (!rising && discrete_.force_active[k]) force_off[k] = true;
    } else if (i < kApproachSpeed0) {
      const int k = i - kControllerContact0;
      const bool in = discrete_.controller.in_contact[k];
      if (rising && !in) ctl_on[k] = true;
      if (!rising && in) ctl_off[k] = true;
    } else if (i == kEscape) {
      escaped = escaped || !rising;
    } else if (i == kTargetSpeed) {
      const bool before = discrete_.controller.predict_path;
      controller_.OnTargetSpeedCrossing(rising, discrete_.controller);
      prediction_changed = prediction_changed || discrete_.controller.predict_path != before;
    }
  }
  const bool contact_changed = force_on[0] || force_on[1] || force_off[0] || force_off[1] ||
                               ctl_on[0] || ctl_on[1] || ctl_off[0] || ctl_off[1];
  *restart = contact_changed || prediction_changed;
  if (!*restart) {
    // Only capture thresholds (or an escape radius crossed inwards): the ODE, the phase and
    // the held command stay as they are, and so does the observation of this point.
    if (escaped) {
      Finish(Outcome::kEscaped, "target beyond the escape radius");
      return true;
    }
    UpdateCaptureCondition(&r);
    return false;
  }
  Changed();
  // Force-law contacts and the impact log.
  const Eigen::Vector2d v_t = x_.segment<2>(L.target_velocity);
  const double w_t = x_(L.target_rate);
  const int qi = ode_.QuadratureIndex();
  for (int k = 0; k < kNumArms; ++k) {
    if (force_on[k]) {
      discrete_.force_active[k] = true;
      ImpactRecord rec;
      rec.arm = k;
      rec.onset = t;
      rec.spin_before = w_t;
      rec.velocity_before = v_t;
      // The quadratures' values at onset, subtracted at release.
      rec.normal_impulse = -x_(qi + CaptureOde::kImpulse0 + 2 * k);
      rec.friction_impulse = -x_(qi + CaptureOde::kImpulse0 + 1 + 2 * k);
      open_impact_[k] = static_cast<int>(result_.impact_log.size());
      result_.impact_log.push_back(rec);
    }
    if (force_off[k]) {
      discrete_.force_active[k] = false;
      if (open_impact_[k] >= 0) {
        auto& rec = result_.impact_log[open_impact_[k]];
        rec.release = t;
        rec.spin_after = w_t;
        rec.velocity_after = v_t;
        rec.normal_impulse += x_(qi + CaptureOde::kImpulse0 + 2 * k);
        rec.friction_impulse += x_(qi + CaptureOde::kImpulse0 + 1 + 2 * k);
        open_impact_[k] = -1;
      }
    }
    if (force_on[k] || force_off[k] || ctl_on[k] || ctl_off[k]) recent_contact_events_.push_back(t);
  }
  // The controller's phases.
  ObserveState();
  ControllerInput in = discrete_.continuous
                           ? ControllerInput{&ode_.data().robot, ode_.data().target_position,
                                             ode_.data().target_velocity}
                           : Measured();
  in.chaser = &ode_.data().robot;
  for (int k = 0; k < kNumArms; ++k) {
    if (ctl_on[k]) {
      ++result_.impacts[k];
      // The controller's contact lies inside a force-law contact (delta_on >= 0 is reached
      // after delta = 0, and both end at the same release).
      if (open_impact_[k] >= 0) result_.impact_log[open_impact_[k]].controller_onset = t;
      controller_.OnContactStart(k, discrete_.controller);
    }
  }
  if (ctl_off[0] || ctl_off[1]) controller_.OnContactEnd(ctl_off, in, discrete_.controller);
  Changed();
  // Chattering (MODEL.md 5.2).
  while (!recent_contact_events_.empty() &&
         recent_contact_events_.front() < t - s_.capture.chatter_window) {
    recent_contact_events_.pop_front();
  }
  if (static_cast<int>(recent_contact_events_.size()) > s_.capture.chatter_events) {
    Finish(Outcome::kFault,
           fmt::format("contact chattering: more than {} contact events within {:.3g} s "
                       "(capture.chatter_events, capture.chatter_window)",
                       s_.capture.chatter_events, s_.capture.chatter_window));
    return true;
  }
  if (escaped) {
    Finish(Outcome::kEscaped, "target beyond the escape radius");
    return true;
  }
  UpdateHeldCommand();
  UpdateCaptureCondition(&r);
  return false;
}

RunResult Run::Execute() {
  const auto wall_start = Clock::now();
  const auto& L = ode_.layout();
  const integrators::IntegratorOptions iopt = EffectiveIntegratorOptions(s_);
  integrator_ = integrators::MakeIntegrator(iopt);
  Vec x0 = Vec::Zero(ode_.FullSize());
  x0.head(L.size) = InitialStateVector(s_);
  discrete_.continuous = s_.sensing.rate_hz <= 0.0;
  // References for the momentum drift (MODEL.md 6), and the totals the momentum formulation
  // keeps.
  {
    dynamics::SystemData<double> initial(s_.model.robot);
    dynamics::EvaluateSystem(s_.model, discrete_.force_active, x0.head(L.size), initial);
    const auto b = dynamics::ComputeBalance(s_.model, initial);
    ode_.SetConservedMomentum(b.linear_momentum, b.angular_momentum);
    p0_ = b.linear_momentum;
    l0_ = b.angular_momentum;
    p_scale_ = b.linear_momentum.norm();
    l_scale_ = std::max(std::abs(b.angular_momentum),
                        std::abs(s_.model.target.inertia * initial.target_rate));
  }
  ode_.Compress(x0, y_);
  integrator_->Initialize(ode_, 0.0, std::span<const double>(y_.data(), y_.size()));
  if (!discrete_.continuous) {
    control_period_ = 1.0 / s_.sensing.rate_hz;
    // Measurements due before t = 0 see the initial state.
    TakeMeasurement(0.0);
    latest_measurement_ = measurements_.front().second;
    measurements_.clear();
    measurements_.reserve(static_cast<size_t>(std::ceil(s_.sensing.delay / control_period_)) + 2);
    next_control_index_ = 1;
    // Sample i is measured at i T - delay and used at i T.
    next_measurement_index_ =
        std::max<long>(1, static_cast<long>(std::ceil(s_.sensing.delay / control_period_ - 1e-9)));
    UpdateHeldCommand();
    State();
    RestartFrom(0.0);
  }
  ObserveState();
  CheckSingular();
  UpdateCaptureCondition(nullptr);
  Record(false);

  const double dt_out = 1.0 / s_.run.output_rate;
  long next_output_index = 1;
  const double t_max = s_.run.t_max;
  while (!done_) {
    if (options_.cancel != nullptr && options_.cancel->load(std::memory_order_relaxed)) {
      Finish(Outcome::kFault, "cancelled");
      break;
    }
    const double t_output = next_output_index * dt_out;
    double t_stop = t_max;
    double t_control = std::numeric_limits<double>::infinity();
    double t_measure = std::numeric_limits<double>::infinity();
    if (!discrete_.continuous) {
      t_control = next_control_index_ * control_period_;
      t_stop = std::min(t_stop, t_control);
      if (s_.sensing.delay > 0.0) {
        t_measure = next_measurement_index_ * control_period_ - s_.sensing.delay;
      }
    }
    const double t_dwell_end = dwell_running_ ? dwell_start_ + s_.capture.dwell
                                              : std::numeric_limits<double>::infinity();
    t_stop = std::min(t_stop, t_dwell_end);
    const double t_out = std::min({t_output, t_stop, t_measure});
    const auto r = integrator_->Advance(t_out, t_stop);
    Moved();
    if (r.status == integrators::AdvanceStatus::kFailure) {
      Finish(Outcome::kFault, "integrator failure: " + r.message);
      break;
    }
    const double t = integrator_->Time();
    State();
    if (!x_.allFinite()) {
      Finish(Outcome::kFault, fmt::format("non-finite state at t = {:.6g} s", t));
      break;
    }
    if (r.status == integrators::AdvanceStatus::kEvent) {
      bool restart = false;
      if (HandleEvents(r, &restart)) {
        Record(true);
        break;
      }
      if (CheckSingular()) {
        Record(true);
        break;
      }
      Record(true);
      if (restart) {
        State();
        RestartFrom(t);
      }
      continue;
    }
    // Reached t_out: which of the grids it belongs to (several may coincide).
    bool restart = false;
    if (t >= t_measure) {
      TakeMeasurement(next_measurement_index_ * control_period_);
      ++next_measurement_index_;
    }
    if (!discrete_.continuous && t >= t_control) {
      if (s_.sensing.delay == 0.0) TakeMeasurement(t);
      // The newest measurement due by now; before the first is due, the initial one stands.
      while (!measurements_.empty() && measurements_.front().first <= t) {
        latest_measurement_ = measurements_.front().second;
        measurements_.erase(measurements_.begin());
      }
      ++next_control_index_;
      auto& cs = discrete_.controller;
      if (cs.phase == Phase::kTrack)
        cs.predict_path = !controller_.TargetIsSlow(latest_measurement_);
      Changed();
      UpdateHeldCommand();
      restart = true;
    }
    if (t >= t_output) {
      ++next_output_index;
      if (CheckSingular()) {
        Record(false);
        break;
      }
      Record(false);
    }
    if (dwell_running_ && t >= t_dwell_end) {
      result_.capture_time = dwell_start_;
      Record(false);
      Finish(Outcome::kCaptured, "captured");
      break;
    }
    if (t >= t_max) {
      Finish(Outcome::kTimeout, "no capture within t_max");
      break;
    }
    if (restart) {
      State();
      RestartFrom(t);
    }
  }
  if (!done_) Finish(Outcome::kFault, "stopped");
  // Final metrics.
  ObserveState();
  const auto& d = ode_.data();
  result_.final_target_spin = d.target_rate;
  const dynamics::Robot& robot = s_.model.robot;
  const Eigen::Vector2d v_g = dynamics::LinearMomentum(robot, d.robot) / robot.TotalMass();
  result_.final_relative_speed = (d.target_velocity - v_g).norm();
  result_.momentum_drift_linear = p_scale_ > 0.0 ? max_dp_ / p_scale_ : max_dp_;
  result_.momentum_drift_angular = l_scale_ > 0.0 ? max_dl_ / l_scale_ : max_dl_;
  result_.stats = integrator_->Stats();
  result_.rtol = EffectiveIntegratorOptions(s_).rtol;
  result_.atol = EffectiveIntegratorOptions(s_).atol;
  result_.wall_time = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return std::move(result_);
}

}  // namespace recap::planner::internal
