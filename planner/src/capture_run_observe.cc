// What a run observes at each point: the state, the peaks (at points and over accepted
// steps), the records, the singularity check, the measurements and the capture condition.
#include "capture_run.h"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include "recap/dynamics/system.h"

namespace recap::planner::internal {

using dynamics::kNumArms;
using Vec = Eigen::VectorXd;

ControllerInput Run::Measured() const { return latest_measurement_; }

void Run::ObserveState() {
  State();
  if (observed_) return;
  observed_ = true;
  // The state's accelerations are not needed here, only what depends on the state itself.
  ode_.EvaluateObservation(integrator_->State());
  // Every observed point counts for the peaks: right after a discrete change (a contact
  // onset, a new held command) the force or torque may jump to its largest value.
  PeakValues v;
  for (int k = 0; k < kNumArms; ++k) v.force[k] = ode_.data().contact[k].force.norm();
  v.torque = ode_.tau().size() > 0 ? ode_.tau().cwiseAbs().maxCoeff() : 0.0;
  v.attitude = std::abs(x_(ode_.layout().q + 2));
  TakePeaks(v);
}

void Run::Record(bool at_event) {
  ObserveState();
  const auto& L = ode_.layout();
  const auto& d = ode_.data();
  const auto balance = dynamics::ComputeBalance(s_.model, d);
  const double t = integrator_->Time();
  // Metrics over every observation (the peaks: ObserveState and ObserveSteps).
  p_scale_ = std::max(p_scale_, s_.model.target.mass * d.target_velocity.norm());
  max_dp_ = std::max(max_dp_, (balance.linear_momentum - p0_).norm());
  max_dl_ = std::max(max_dl_, std::abs(balance.angular_momentum - l0_));
  result_.energy_dissipated = x_(ode_.QuadratureIndex());
  if (!options_.record_samples && options_.sample_sink == nullptr) return;
  Sample smp;
  smp.t = t;
  smp.at_event = at_event;
  smp.phase = discrete_.controller.phase;
  smp.tracking_arm = discrete_.controller.tracking_arm;
  smp.base = x_.segment<3>(L.q);
  smp.base_velocity = x_.segment<3>(L.qd);
  smp.target << d.target_position, d.target_angle;
  smp.target_velocity = d.target_velocity;
  smp.target_rate = d.target_rate;
  for (int k = 0; k < kNumArms; ++k) {
    smp.force_on_target += d.contact[k].force;
    smp.torque_on_target += d.contact[k].target_torque;
    smp.penetration[k] = d.contact[k].kin.penetration;
    smp.normal_force[k] = d.contact[k].normal_force;
    smp.friction_force[k] = d.contact[k].friction_force;
    smp.force_contact[k] = d.contact[k].active;
    smp.tip[k] = d.robot.tip_position[k];
  }
  smp.chaser_momentum = balance.chaser_linear_momentum;
  smp.target_momentum = balance.target_linear_momentum;
  smp.total_momentum = balance.linear_momentum;
  smp.chaser_angular_momentum = balance.chaser_angular_momentum;
  smp.target_angular_momentum = balance.target_angular_momentum;
  smp.total_angular_momentum = balance.angular_momentum;
  smp.kinetic_energy = balance.kinetic_energy;
  smp.contact_potential = balance.contact_potential;
  smp.energy_dissipated = x_(ode_.QuadratureIndex());
  smp.actuator_work = x_(ode_.QuadratureIndex() + 1);
  smp.min_singular_value = result_.min_singular_value;
  smp.joints = x_.segment(L.q + 3, L.joints);
  smp.torques = ode_.tau();
  if (options_.sample_sink != nullptr) options_.sample_sink->Take(smp);
  if (options_.record_samples) result_.samples.push_back(std::move(smp));
}

Run::PeakValues Run::PeaksAt(double t, const integrators::DenseOutput& x) {
  if (peak_y_.size() != ode_.Size()) peak_y_.setZero(ode_.Size());  // quadratures: unread
  x.EvaluateWithoutQuadratures(t, std::span<double>(peak_y_.data(), peak_y_.size()));
  ode_.EvaluateForPeaks(AsSpan(peak_y_));
  PeakValues v;
  const auto& d = ode_.data();
  for (int k = 0; k < kNumArms; ++k) v.force[k] = d.contact[k].force.norm();
  v.torque = ode_.tau().size() > 0 ? ode_.tau().cwiseAbs().maxCoeff() : 0.0;
  v.attitude = std::abs(peak_y_(ode_.layout().q + 2));
  return v;
}

void Run::TakePeaks(const PeakValues& v) {
  for (int k = 0; k < kNumArms; ++k) {
    result_.peak_contact_force = std::max(result_.peak_contact_force, v.force[k]);
    if (open_impact_[k] >= 0) {
      auto& rec = result_.impact_log[open_impact_[k]];
      rec.peak_force = std::max(rec.peak_force, v.force[k]);
    }
  }
  result_.peak_joint_torque = std::max(result_.peak_joint_torque, v.torque);
  result_.peak_base_attitude = std::max(result_.peak_base_attitude, v.attitude);
}

void Run::ObserveSteps(double t0, double t1, const integrators::DenseOutput& x) {
  // One evaluation per observed piece, at its end. Where the middle of the last three values
  // (of one smooth stretch: no restart among them) is the largest, the parabola through them
  // estimates the maximum between, to third order in the step.
  // After a restart the history starts again: the start point itself was observed by
  // ObserveState with the new discrete state.
  if (peak_history_ > 0 && peak_times_[1] != t0) peak_history_ = 0;
  const PeakValues b = PeaksAt(t1, x);
  TakePeaks(b);
  if (peak_history_ >= 2) {
    const double ta = peak_times_[0], tm = peak_times_[1];
    const PeakValues& a = peak_values_[0];
    const PeakValues& m = peak_values_[1];
    const auto vertex = [&](double fa, double fm, double fb) {
      if (!(fm >= fa && fm > fb)) return fm;
      // Newton form of the parabola through (ta, fa), (tm, fm), (t1, fb).
      const double d1 = (fm - fa) / (tm - ta), d2 = (fb - fm) / (t1 - tm);
      const double c = (d2 - d1) / (t1 - ta);
      if (!(c < 0.0)) return fm;
      const double t_star = 0.5 * (ta + tm) - d1 / (2.0 * c);
      if (!(t_star > ta && t_star < t1)) return fm;
      return fa + d1 * (t_star - ta) + c * (t_star - ta) * (t_star - tm);
    };
    PeakValues refined = m;
    for (int k = 0; k < kNumArms; ++k)
      refined.force[k] = vertex(a.force[k], m.force[k], b.force[k]);
    refined.torque = vertex(a.torque, m.torque, b.torque);
    // The servo torque is clipped: an estimate can never exceed the clip.
    refined.torque = std::min(refined.torque, s_.control.tau_max);
    TakePeaks(refined);
  }
  peak_times_[0] = peak_times_[1];
  peak_values_[0] = peak_values_[1];
  peak_times_[1] = t1;
  peak_values_[1] = b;
  peak_history_ = std::min(peak_history_ + 1, 2);
}

bool Run::CheckSingular() {
  // At the integrator's current point: ode_.data_ may hold a trial state of the last
  // right-hand-side call or a point the step observer looked at.
  ObserveState();
  dynamics::TipJacobians<double> tips;
  dynamics::ComputeTipJacobians(s_.model.robot, ode_.data().robot, tips);
  const double sigma = smallest_singular_value_(tips.generalized);
  result_.min_singular_value = std::min(result_.min_singular_value, sigma);
  if (sigma < s_.capture.singular_tol) {
    Finish(Outcome::kFault,
           fmt::format("generalised Jacobian singular: smallest singular value {:.3g} below "
                       "capture.singular_tol = {:.3g}",
                       sigma, s_.capture.singular_tol));
    return true;
  }
  return false;
}

void Run::TakeMeasurement(double use_time) {
  const auto& L = ode_.layout();
  State();
  ControllerInput m;
  m.chaser = &ode_.data().robot;
  m.target_position = x_.segment<2>(L.target_position);
  m.target_velocity = x_.segment<2>(L.target_velocity);
  if (s_.sensing.noise_position > 0.0 || s_.sensing.noise_velocity > 0.0) {
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int i = 0; i < 2; ++i) m.target_position(i) += s_.sensing.noise_position * normal(rng_);
    for (int i = 0; i < 2; ++i) m.target_velocity(i) += s_.sensing.noise_velocity * normal(rng_);
  }
  measurements_.emplace_back(use_time, m);
}

// The command held until the next controller sample, from the latest usable measurement.
void Run::UpdateHeldCommand() {
  if (discrete_.continuous) return;
  ObserveState();  // kinematics and H at the current state (the robot's own sensors)
  latest_measurement_.chaser = &ode_.data().robot;
  ControllerInput in = latest_measurement_;
  in.chaser = &ode_.data().robot;
  controller_.JointRates(discrete_.controller, in, ode_.controller_workspace(),
                         discrete_.held_rates);
  Changed();
}

void Run::Finish(Outcome outcome, std::string message) {
  if (done_) return;
  done_ = true;
  result_.outcome = outcome;
  result_.message = std::move(message);
  result_.end_time = integrator_ ? integrator_->Time() : 0.0;
  // A contact still on at the end (the squeeze of a capture) has no release, but its
  // impulses so far: the onset values were stored negated, so add the current ones.
  if (x_.size() == ode_.FullSize()) {
    const int qi = ode_.QuadratureIndex();
    for (int k = 0; k < kNumArms; ++k) {
      if (open_impact_[k] < 0) continue;
      auto& rec = result_.impact_log[open_impact_[k]];
      rec.normal_impulse += x_(qi + CaptureOde::kImpulse0 + 2 * k);
      rec.friction_impulse += x_(qi + CaptureOde::kImpulse0 + 1 + 2 * k);
      open_impact_[k] = -1;
    }
  }
}

void Run::UpdateCaptureCondition(const integrators::AdvanceResult* r) {
  // Threshold flags: fired events give the side they crossed to; the others are read off
  // their (non-zero) values.
  State();
  std::array<double, kNumEvents> g;
  ode_.FullEvents(integrator_->Time(), x_, g);
  for (int i = 0; i < 2 * kNumArms; ++i) slow_flags_[i] = g[kApproachSpeed0 + i] > 0.0;
  if (r != nullptr) {
    for (size_t e = 0; e < r->events.size(); ++e) {
      const int i = r->events[e];
      if (i >= kApproachSpeed0 && i < kEscape) slow_flags_[i - kApproachSpeed0] = r->signs[e] > 0;
    }
  }
  const bool both = discrete_.force_active[0] && discrete_.force_active[1];
  const bool holds =
      both && std::all_of(slow_flags_.begin(), slow_flags_.end(), [](bool b) { return b; });
  if (holds && !dwell_running_) {
    dwell_running_ = true;
    dwell_start_ = integrator_->Time();
  } else if (!holds) {
    dwell_running_ = false;
  }
}

}  // namespace recap::planner::internal
