// One capture run: the event and phase logic of MODEL.md 5-6 around the integrator.
//
// The capture ODE (capture_ode.h) is the system the integrator sees; a Run is everything
// that changes while it is integrated: the discrete state's updates at events, the held
// command, the measurements, the peaks, the capture condition's dwell clock, the records.
// Split in two files: capture_run.cc (the loop and the events) and capture_run_observe.cc
// (what is observed at each point: state, peaks, records, singularity, capture condition).
#pragma once

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "capture_ode.h"
#include "smallest_singular_value.h"
#include "recap/integrators/integrator.h"
#include "recap/planner/simulator.h"

namespace recap::planner::internal {

class Run final : public CaptureOde::StepObserver {
 public:
  static constexpr int kNumArms = dynamics::kNumArms;

  Run(const Scenario& s, const SimulationOptions& options)
      : s_(s),
        options_(options),
        controller_(s.model.robot, s.model.target.radius, s.control, ApproachDirection(s)),
        discrete_(s.model.robot.NumJoints()),
        ode_(s, controller_, options.formulation, discrete_),
        rng_(s.sensing.seed) {
    ode_.SetStepObserver(this);
  }

  RunResult Execute();

 private:
  using Clock = std::chrono::steady_clock;
  using Vec = Eigen::VectorXd;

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
      x_ = ode_.ExpandPoint(integrator_->State());  // the point's observation starts from it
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
  DiscreteState discrete_;  // what the events and samples change; ode_ reads it
  CaptureOde ode_;
  std::unique_ptr<integrators::Integrator> integrator_;
  std::mt19937_64 rng_;
  RunResult result_;
  Vec x_, y_;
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
  // (time of use, value), oldest first: a FIFO of at most delay / period + 1 entries, in a
  // vector reserved at the start so that a sample allocates nothing.
  std::vector<std::pair<double, ControllerInput>> measurements_;
  long next_measurement_index_ = 0;
  ControllerInput latest_measurement_;
  // Momentum drift references.
  Eigen::Vector2d p0_ = Eigen::Vector2d::Zero();
  double l0_ = 0.0, p_scale_ = 0.0, l_scale_ = 0.0, max_dp_ = 0.0, max_dl_ = 0.0;
  std::array<int, kNumArms> open_impact_{-1, -1};
  // The singularity check: sigma_min(J_g), warm-started from the last point's.
  SmallestSingularValue smallest_singular_value_;
  // Peak tracking over accepted steps.
  Vec peak_y_;
  // The last two evaluated points of the current smooth stretch (peak_history_ of them).
  std::array<double, 2> peak_times_{NAN, NAN};
  std::array<PeakValues, 2> peak_values_;
  int peak_history_ = 0;
};

}  // namespace recap::planner::internal
