#include "recap/planner/simulator.h"

#include <fmt/core.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <chrono>
#include <deque>
#include <limits>
#include <random>
#include <stdexcept>

#include "capture_ode.h"
#include "recap/dynamics/system.h"

namespace recap::planner {

using dynamics::kNumArms;
using Vec = Eigen::VectorXd;
using internal::ArmFlags;
using internal::CaptureOde;
using namespace internal;  // the event indices

const char* ToString(Outcome outcome) {
  switch (outcome) {
    case Outcome::kCaptured:
      return "CAPTURED";
    case Outcome::kEscaped:
      return "ESCAPED";
    case Outcome::kTimeout:
      return "TIMEOUT";
    case Outcome::kFault:
      return "FAULT";
  }
  return "?";
}

namespace {

Vec InitialChaserCoordinates(const Scenario& s) {
  const dynamics::Robot& robot = s.model.robot;
  Vec q = Vec::Zero(robot.Dof());
  q(0) = s.initial.base_position.x();
  q(1) = s.initial.base_position.y();
  q(2) = s.initial.base_angle;
  for (int k = 0; k < kNumArms; ++k) {
    const int offset = robot.JointOffset(k);
    for (int j = 0; j < robot.NumLinks(k); ++j) q(offset + j) = s.initial.joint_angles[k][j];
  }
  return q;
}

// sigma_min(J_g) from the eigenvalues of the 6 x 6 J_g J_g^T (its squared singular values):
// a fixed-size symmetric eigensolver costs a tenth of a general SVD. For an arm with fewer
// than 3 joints J_g has rank below 6 and sigma_min is 0 by definition; use J_g^T J_g then.
double SmallestSingularValue(const dynamics::Robot& robot, const dynamics::RobotData<double>& d) {
  dynamics::TipJacobians<double> tips;
  dynamics::ComputeTipJacobians(robot, d, tips);
  const auto& J = tips.generalized;
  if (J.cols() >= 6) {
    const Eigen::Matrix<double, 6, 6> gram = J * J.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(gram, Eigen::EigenvaluesOnly);
    return std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
  }
  const Eigen::MatrixXd gram = J.transpose() * J;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
}

// The whole run: the event and phase logic of MODEL.md 5-6 around the integrator.
class Run final : public CaptureOde::StepObserver {
 public:
  Run(const Scenario& s, const SimulationOptions& options)
      : s_(s),
        options_(options),
        controller_(s.model.robot, s.model.target.radius, s.control, ApproachDirection(s)),
        ode_(s, controller_, options.formulation),
        rng_(s.sensing.seed) {
    ode_.SetStepObserver(this);
  }

  RunResult Execute();

 private:
  using Clock = std::chrono::steady_clock;

  // One observation per point: ObserveState evaluates the system once at the integrator's
  // current point (ode_.data(), ode_.tau()) and the peaks there; events, recording, the
  // singularity check and the held command share it until the point or the discrete state
  // changes (Moved, Changed).
  void ObserveState();
  // The peaks between output points: every accepted step is evaluated at its end, and a
  // maximum between steps is refined by a parabola, so a contact shorter than an output
  // period still gives its true maximum.
  void ObserveSteps(double t0, double t1, const integrators::DenseOutput& x) override;
  struct PeakValues {
    std::array<double, kNumArms> force{0.0, 0.0};  // |F_P,k|
    double torque = 0.0;                          // max_i |tau_i|
    double attitude = 0.0;                        // |theta0|
  };
  PeakValues PeaksAt(double t, const integrators::DenseOutput& x);
  void TakePeaks(const PeakValues& v);
  void Record(bool at_event);
  // Handles the located events at the current point. Returns true when the run ends there;
  // sets *restart when the discrete state changed, so the right-hand side jumps and the
  // integrator must forget its history (a capture threshold crossing changes nothing in the
  // ODE: the integrator just goes on).
  bool HandleEvents(const integrators::AdvanceResult& r, bool* restart);
  void UpdateCaptureCondition(const integrators::AdvanceResult* r);
  ControllerInput Measured() const;
  void TakeMeasurement(double use_time);  // queued for the control sample at use_time
  void UpdateHeldCommand();
  bool CheckSingular();
  void Finish(Outcome outcome, std::string message);
  // The full state (with the base velocity) at the integrator's current point.
  const Vec& State() {
    if (!state_current_) {
      ode_.Expand<double>(integrator_->State(), x_, expand_robot_);
      state_current_ = true;
    }
    return x_;
  }
  // The integrator moved to a new point: the state and the observation are stale.
  void Moved() {
    state_current_ = false;
    observed_ = false;
  }
  // The discrete state changed (contact flags, phase, held command): the observation is stale.
  void Changed() { observed_ = false; }
  // Restart the integrator from the full state x_ (after a discrete change).
  void RestartFrom(double t) {
    peak_history_ = 0;  // the right-hand side may jump here
    Changed();
    ode_.Compress(x_, y_);
    integrator_->Restart(t, std::span<const double>(y_.data(), y_.size()));
  }

  const Scenario& s_;
  SimulationOptions options_;
  CaptureController controller_;
  CaptureOde ode_;
  std::unique_ptr<integrators::Integrator> integrator_;
  std::mt19937_64 rng_;
  RunResult result_;
  Vec x_, xdot_, y_;
  dynamics::RobotData<double> expand_robot_{s_.model.robot};  // State()'s kinematics and H
  bool state_current_ = false, observed_ = false;
  bool done_ = false;
  // Capture detection.
  std::array<bool, 2 * kNumArms> slow_flags_{};  // |delta_dot_k| < v_tol, |v_s,k| < v_tol
  bool dwell_running_ = false;
  double dwell_start_ = 0.0;
  // Chattering detection.
  std::deque<double> recent_contact_events_;
  // Sampled control.
  double control_period_ = 0.0;
  long next_control_index_ = 0;
  std::deque<std::pair<double, ControllerInput>> measurements_;  // (time of use, value)
  long next_measurement_index_ = 0;
  ControllerInput latest_measurement_;
  // Momentum drift references.
  Eigen::Vector2d p0_ = Eigen::Vector2d::Zero();
  double l0_ = 0.0, p_scale_ = 0.0, l_scale_ = 0.0, max_dp_ = 0.0, max_dl_ = 0.0;
  std::array<int, kNumArms> open_impact_{-1, -1};
  // Peak tracking over accepted steps.
  Vec peak_y_;
  // The last two evaluated points of the current smooth stretch (peak_history_ of them).
  std::array<double, 2> peak_times_{NAN, NAN};
  std::array<PeakValues, 2> peak_values_;
  int peak_history_ = 0;
};

ControllerInput Run::Measured() const { return latest_measurement_; }

void Run::ObserveState() {
  State();
  if (observed_) return;
  observed_ = true;
  xdot_.resize(x_.size());
  ode_.Evaluate(x_, xdot_);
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
  if (!options_.record_samples) return;
  Sample smp;
  smp.t = t;
  smp.at_event = at_event;
  smp.phase = ode_.controller_state.phase;
  smp.tracking_arm = ode_.controller_state.tracking_arm;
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
  result_.samples.push_back(std::move(smp));
}

Run::PeakValues Run::PeaksAt(double t, const integrators::DenseOutput& x) {
  peak_y_.resize(ode_.Size());
  x.Evaluate(t, std::span<double>(peak_y_.data(), peak_y_.size()));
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
    for (int k = 0; k < kNumArms; ++k) refined.force[k] = vertex(a.force[k], m.force[k], b.force[k]);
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
  const double sigma = SmallestSingularValue(s_.model.robot, ode_.data().robot);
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
  if (ode_.continuous) return;
  ObserveState();  // kinematics and H at the current state (the robot's own sensors)
  latest_measurement_.chaser = &ode_.data().robot;
  ControllerInput in = latest_measurement_;
  in.chaser = &ode_.data().robot;
  controller_.JointRates(ode_.controller_state, in, ode_.controller_workspace(), ode_.held_rates);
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
  const bool both = ode_.force_active[0] && ode_.force_active[1];
  const bool holds = both && std::all_of(slow_flags_.begin(), slow_flags_.end(), [](bool b) { return b; });
  if (holds && !dwell_running_) {
    dwell_running_ = true;
    dwell_start_ = integrator_->Time();
  } else if (!holds) {
    dwell_running_ = false;
  }
}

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
      if (rising && !ode_.force_active[k]) force_on[k] = true;
      if (!rising && ode_.force_active[k]) force_off[k] = true;
    } else if (i < kApproachSpeed0) {
      const int k = i - kControllerContact0;
      const bool in = ode_.controller_state.in_contact[k];
      if (rising && !in) ctl_on[k] = true;
      if (!rising && in) ctl_off[k] = true;
    } else if (i == kEscape) {
      escaped = escaped || !rising;
    } else if (i == kTargetSpeed) {
      const bool before = ode_.controller_state.predict_path;
      controller_.OnTargetSpeedCrossing(rising, ode_.controller_state);
      prediction_changed = prediction_changed || ode_.controller_state.predict_path != before;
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
      ode_.force_active[k] = true;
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
      ode_.force_active[k] = false;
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
  ControllerInput in = ode_.continuous ? ControllerInput{&ode_.data().robot, ode_.data().target_position,
                                                          ode_.data().target_velocity}
                                        : Measured();
  in.chaser = &ode_.data().robot;
  for (int k = 0; k < kNumArms; ++k) {
    if (ctl_on[k]) {
      ++result_.impacts[k];
      // The controller's contact lies inside a force-law contact (delta_on >= 0 is reached
      // after delta = 0, and both end at the same release).
      if (open_impact_[k] >= 0) result_.impact_log[open_impact_[k]].controller_onset = t;
      controller_.OnContactStart(k, ode_.controller_state);
    }
  }
  if (ctl_off[0] || ctl_off[1]) controller_.OnContactEnd(ctl_off, in, ode_.controller_state);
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
  x0.head(L.size) = InitialState(s_);
  ode_.continuous = s_.sensing.rate_hz <= 0.0;
  // References for the momentum drift (MODEL.md 6), and the totals the momentum formulation
  // keeps.
  {
    dynamics::SystemData<double> initial(s_.model.robot);
    dynamics::EvaluateSystem(s_.model, ode_.force_active, x0.head(L.size), initial);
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
  if (!ode_.continuous) {
    control_period_ = 1.0 / s_.sensing.rate_hz;
    // Measurements due before t = 0 see the initial state.
    TakeMeasurement(0.0);
    latest_measurement_ = measurements_.front().second;
    measurements_.clear();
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
    if (!ode_.continuous) {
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
    if (!ode_.continuous && t >= t_control) {
      if (s_.sensing.delay == 0.0) TakeMeasurement(t);
      // The newest measurement due by now; before the first is due, the initial one stands.
      while (!measurements_.empty() && measurements_.front().first <= t) {
        latest_measurement_ = measurements_.front().second;
        measurements_.pop_front();
      }
      ++next_control_index_;
      auto& cs = ode_.controller_state;
      if (cs.phase == Phase::kTrack) cs.predict_path = !controller_.TargetIsSlow(latest_measurement_);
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

}  // namespace

Eigen::Vector2d ApproachDirection(const Scenario& s) {
  const auto tips = InitialGeometry(s).tips;
  return (tips[1] - tips[0]).normalized();
}

Eigen::VectorXd InitialState(const Scenario& s) {
  const dynamics::Robot& robot = s.model.robot;
  const dynamics::StateLayout L(robot);
  Vec x = Vec::Zero(L.size);
  const Vec q = InitialChaserCoordinates(s);
  x.segment(L.q, L.dof) = q;
  x.segment<2>(L.target_position) = InitialGeometry(s).target;
  x(L.target_angle) = s.initial.target_angle;
  x.segment<2>(L.target_velocity) = s.initial.target_velocity;
  x(L.target_rate) = s.initial.target_spin;
  x.segment(L.phi_ref, L.joints) = q.tail(L.joints);  // phi_ref(0) = phi(0)
  return x;
}

ErrorEstimate EstimateIntegrationError(const Scenario& scenario, const RunResult& run,
                                       const SimulationOptions& options) {
  Scenario reference = scenario;
  reference.contact_scaled_tolerances = false;  // run.rtol/atol already carry the scaling
  // A hundredth of the tolerances, but not below rtol 1e-12: nearer to round-off the
  // reference's own error is no longer small (its t_c wandered by 0.3 s at K_n = 1e6 N/m).
  const double factor = std::max(0.01, std::min(1.0, 1e-12 / run.rtol));
  reference.integrator.rtol = run.rtol * factor;
  reference.integrator.atol = run.atol * factor;
  SimulationOptions o = options;
  o.record_samples = false;
  const RunResult ref = Simulate(reference, o);
  ErrorEstimate e;
  e.reference_rtol = reference.integrator.rtol;
  e.reference_atol = reference.integrator.atol;
  e.same_outcome = ref.outcome == run.outcome;
  e.reference_capture_time = ref.capture_time;
  if (run.outcome == Outcome::kCaptured && ref.outcome == Outcome::kCaptured) {
    e.capture_time = std::abs(run.capture_time - ref.capture_time);
  }
  std::vector<const ImpactRecord*> a, b;
  for (const ImpactRecord& r : run.impact_log)
    if (r.SeenByController()) a.push_back(&r);
  for (const ImpactRecord& r : ref.impact_log)
    if (r.SeenByController()) b.push_back(&r);
  e.same_impacts = a.size() == b.size() &&
                   std::equal(a.begin(), a.end(), b.begin(), [](auto* x, auto* y) {
                     return x->arm == y->arm;
                   });
  if (e.same_impacts) {
    e.onsets = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      e.onsets = std::max({e.onsets, std::abs(a[i]->onset - b[i]->onset),
                           std::abs(a[i]->controller_onset - b[i]->controller_onset)});
    }
  }
  return e;
}

OdeCost MeasureOdeCost(const Scenario& s, int calls) {
  if (std::string e = s.Validate(); !e.empty()) throw std::invalid_argument(e);
  const CaptureController controller(s.model.robot, s.model.target.radius, s.control,
                                     ApproachDirection(s));
  CaptureOde ode(s, controller, Formulation::kMomentum);
  const dynamics::StateLayout L(s.model.robot);
  Vec x0 = Vec::Zero(ode.FullSize());
  x0.head(L.size) = InitialState(s);
  {
    dynamics::SystemData<double> initial(s.model.robot);
    dynamics::EvaluateSystem(s.model, ode.force_active, x0.head(L.size), initial);
    const auto b = dynamics::ComputeBalance(s.model, initial);
    ode.SetConservedMomentum(b.linear_momentum, b.angular_momentum);
  }
  Vec y, ydot(ode.Size());
  ode.Compress(x0, y);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(ode.Size(), ode.Size());
  OdeCost cost;
  cost.size = ode.Size();
  const int n = std::max(1, calls);
  const auto cpu = [] { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  double start = cpu();
  for (int i = 0; i < n; ++i) ode.Rhs(0.0, AsSpan(y), AsSpan(ydot));
  cost.rhs_s = (cpu() - start) / n;
  start = cpu();
  for (int i = 0; i < n; ++i) ode.Jacobian(0.0, AsSpan(y), J);
  cost.jacobian_s = (cpu() - start) / n;
  return cost;
}

RunResult Simulate(const Scenario& scenario, const SimulationOptions& options) {
  if (std::string e = scenario.Validate(); !e.empty()) throw std::invalid_argument(e);
  Run run(scenario, options);
  return run.Execute();
}

}  // namespace recap::planner
