// The capture ODE: the constant system of one run (model, controller, formulation). It reads
// the discrete state (contact flags, controller phase, held command) from a DiscreteState
// the run owns and changes between integrator restarts (capture_run.h); it changes nothing
// but its own scratch, and knows nothing of outputs.
//
//   y = [ dynamics state (dynamics::StateLayout) | quadratures ], less the base velocity in
//   the momentum formulation (it follows from the conserved totals), and
//   y' = f(y) through the same templated code for doubles (Rhs) and for forward-mode Jets
//   (Jacobian: the exact df/dy of the dynamics and of the control law).
//
// The quadratures (dissipated energy, actuator work, per arm the normal and friction
// impulse) feed nothing back: their columns of df/dy are zero. They are the last
// kNumQuadratures components of y (OdeSystem::NumQuadratures), so CVODE integrates them
// apart from its Newton system (27 unknowns there for the paper robot, not 33), and asks for
// their derivative through QuadratureRhs: the contact forces and servo torques only, at
// CVODE's corrected state of each step, which is also where the step observer's
// EvaluateForPeaks looks next; EvaluateForPeaks reuses that evaluation.
#pragma once

#include <ceres/jet.h>

#include <Eigen/Core>
#include <array>
#include <memory>
#include <span>

#include "recap/dynamics/system.h"
#include "recap/integrators/ode.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner::internal {

using ArmFlags = std::array<bool, dynamics::kNumArms>;
template <typename S>
using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;

inline std::span<const double> AsSpan(const Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}
inline std::span<double> AsSpan(Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}

// Event functions of the capture ODE, in this order.
enum EventIndex : int {
  kForceContact0 = 0,       // delta_k = 0: force law on (rising) / off (falling)
  kControllerContact0 = 2,  // delta_k = delta_on rising (off) / delta_k = 0 falling (on)
  kApproachSpeed0 = 4,      // capture thresholds: v_tol^2 - delta_dot_k^2 (both touching)
  kSlipSpeed0 = 6,          // v_tol^2 - v_s,k^2 (both touching)
  kEscape = 8,              // R^2 - |p_t - r0|^2
  kTargetSpeed = 9,         // |v_t|^2 - v_min^2 (continuous control, TRACK)
  kNumEvents = 10,
};

// The discrete state of the hybrid system: what a run changes at events and controller
// samples, between integrator restarts. The ODE only reads it.
struct DiscreteState {
  explicit DiscreteState(int joints) : held_rates(Eigen::VectorXd::Zero(joints)) {}
  ArmFlags force_active{false, false};  // the force law's contacts (delta_k = 0 events)
  ControllerState controller;           // phase, tracking arm, the controller's contacts
  bool continuous = true;               // false: held_rates (sampled control)
  Eigen::VectorXd held_rates;           // phi_dot_d held until the next controller sample
};

// Everything one evaluation of f computes, for one scalar type, allocated once.
template <typename S>
struct OdeWorkspace {
  explicit OdeWorkspace(const dynamics::Robot& robot, int full_size)
      : data(robot),
        rates(VecX<S>::Zero(robot.NumJoints())),
        tau(VecX<S>::Zero(robot.NumJoints())),
        x(VecX<S>::Zero(full_size)),
        xdot(VecX<S>::Zero(full_size)) {}
  dynamics::SystemData<S> data;
  BasicControllerWorkspace<S> controller;
  VecX<S> rates, tau;  // phi_dot_d and the servo torques
  VecX<S> x, xdot;     // the full state and its derivative (with the base velocity)
};

class CaptureOde final : public integrators::OdeSystem {
 public:
  // Quadratures, in this order: dissipated energy, actuator work, then per arm the normal
  // and friction impulse.
  static constexpr int kNumQuadratures = 2 + 2 * dynamics::kNumArms;
  static constexpr int kImpulse0 = 2;
  // Forward-mode Jets of this many directions; the Jacobian takes ceil(columns / kJetWidth)
  // passes (one for the paper robot's 27; 14 measured no faster).
  static constexpr int kJetWidth = 28;
  using Jet = ceres::Jet<double, kJetWidth>;

  // `discrete` must outlive the ODE; the run changes it between integrator restarts.
  CaptureOde(const Scenario& s, const CaptureController& controller, Formulation formulation,
             const DiscreteState& discrete);
  ~CaptureOde() override;

  // The integrated state: the full state (dynamics::StateLayout plus the quadratures), less
  // the base velocity in the momentum formulation.
  int Size() const override { return FullSize() - (reduced_ ? dynamics::kBaseDof : 0); }
  int FullSize() const { return layout_.size + kNumQuadratures; }
  int NumEvents() const override { return kNumEvents; }
  const dynamics::StateLayout& layout() const { return layout_; }
  int QuadratureIndex() const { return layout_.size; }

  // Momentum formulation: the base velocity is not integrated but follows from the conserved
  // totals, so linear and angular momentum hold to round-off whatever the tolerance:
  //   P_c = P - m_t v_t,  L_c = L - (m_t p_t x v_t + I_t w_t)        (chaser's share)
  //   l_b = [P_c; L_c - r0 x P_c]  (conjugate to x0, y0, theta0)
  //   base velocity = H_b^-1 (l_b - H_bm phi_dot)
  void SetConservedMomentum(const Eigen::Vector2d& linear, double angular) {
    linear_momentum_ = linear;
    angular_momentum_ = angular;
  }
  // The full state x of the integrated y. In the momentum formulation, rd then holds the
  // kinematics' positions (dynamics::ForwardPositions) and H at x's positions, not its
  // velocities: UpdateVelocities with x's velocities comes next wherever they are read.
  template <typename S>
  void Expand(std::span<const S> y, VecX<S>& x, dynamics::RobotData<S>& rd) const;
  void Expand(std::span<const double> y, Eigen::VectorXd& x) {
    observation_valid_ = false;  // writes w_.data.robot
    expansion_valid_ = false;
    Expand<double>(y, x, w_.data.robot);
  }
  // The full state at a point of the run (the integrator's current y), expanded into the
  // observation's workspace: an observation at the same y (EvaluateObservation) then starts
  // from these kinematics and this H instead of expanding y again.
  // (expansion_reuses() counts the expansions taken over, by an observation or by another
  // ExpandPoint at the same y.)
  const Eigen::VectorXd& ExpandPoint(std::span<const double> y);
  long expansion_reuses() const { return expansion_reuses_; }
  template <typename S>
  void Compress(const VecX<S>& x, std::span<S> y) const;
  void Compress(const Eigen::VectorXd& x, Eigen::VectorXd& y) const {
    y.resize(Size());
    Compress<double>(x, std::span<double>(y.data(), y.size()));
  }

  // Full evaluation at the full state x: kinematics, contact, command, torques,
  // accelerations. Leaves everything in ws for the caller to read.
  // `mass_matrix_ready`: Expand has just put H at these positions into ws.data.
  template <typename S>
  void Evaluate(const VecX<S>& x, OdeWorkspace<S>& ws, bool mass_matrix_ready) const;
  // At the full state x with the double workspace (data(), tau(), ...).
  void Evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& xdot);

  int Rhs(double t, std::span<const double> y, std::span<double> ydot) override;
  int NumQuadratures() const override { return kNumQuadratures; }
  // The quadratures' derivative at y into the tail of ydot, without the accelerations (the
  // same values Rhs computes there); the rest of ydot is left as it is.
  int QuadratureRhs(double t, std::span<const double> y, std::span<double> ydot) override;
  // What the peaks need at y, without the accelerations: the contact forces
  // (data().contact) and the servo torques (tau()), the same values Rhs computes there. When
  // QuadratureRhs last ran at this y (its quadratures aside) under the same discrete state,
  // they are copied from that evaluation instead of computed again (peak_reuses() counts it).
  void EvaluateForPeaks(std::span<const double> y);
  long peak_reuses() const { return peak_reuses_; }
  // What an observation of the state at y needs, without the accelerations: the kinematics,
  // H, the contact forces and the servo torques in data() and tau() (the numbers Rhs
  // computes there). When the last evaluation into data() was this one (EvaluateForPeaks
  // at an output point: the step observer looks there first), nothing is computed again
  // (observation_reuses() counts it).
  void EvaluateObservation(std::span<const double> y);
  long observation_reuses() const { return observation_reuses_; }
  // The exact df/dy (IntegratorOptions::system_jacobian = false: CVODE's difference
  // quotients instead).
  bool HasJacobian() const override { return true; }
  int Jacobian(double t, std::span<const double> y, Eigen::Ref<Eigen::MatrixXd> J) override;
  // The positions whose derivative is a velocity of y: the joint angles (and the base's in
  // the full formulation; in the momentum formulation its velocity is not in y) and the
  // target's coordinates.
  std::vector<KinematicPair> KinematicPairs() const override;

  // At a y QuadratureRhs has just been evaluated at (CVODE's check at each step's end), the
  // events are read off that evaluation (event_reuses() counts it).
  void Events(double t, std::span<const double> y, std::span<double> g) override;
  void FullEvents(double t, const Eigen::VectorXd& x, std::span<double> g);
  long event_reuses() const { return event_reuses_; }

  // Accepted steps go to the run's peak tracker (the true maxima of MODEL.md 6's peaks).
  struct StepObserver {
    virtual ~StepObserver() = default;
    virtual void ObserveSteps(double t0, double t1, const integrators::DenseOutput& x) = 0;
  };
  void SetStepObserver(StepObserver* observer) { step_observer_ = observer; }
  bool WantsSteps() const override { return step_observer_ != nullptr; }
  void ObserveSteps(double t0, double t1, const integrators::DenseOutput& x) override {
    step_observer_->ObserveSteps(t0, t1, x);
  }

  // The last double evaluation (Rhs or Evaluate).
  const dynamics::SystemData<double>& data() const { return w_.data; }
  const Eigen::VectorXd& tau() const { return w_.tau; }
  ControllerWorkspace& controller_workspace() { return w_.controller; }

  const DiscreteState& discrete() const { return discrete_; }

 private:
  template <typename S>
  int EvaluateReduced(std::span<const S> y, std::span<S> ydot, OdeWorkspace<S>& ws) const;
  // The contact forces and the servo torques at y into ws (EvaluateForPeaks, QuadratureRhs).
  void EvaluateIntegrands(std::span<const double> y, OdeWorkspace<double>& ws) const;
  // Whether the discrete state now is the one QuadratureRhs last evaluated under.
  bool SameDiscreteStateAsIntegrands() const;
  // Whether QuadratureRhs was last evaluated at y (its quadratures aside).
  bool IntegrandsAt(std::span<const double> y) const;
  // EvaluateIntegrands into w_, kept as the observation at y.
  void EvaluateIntegrandsForObservation(std::span<const double> y);
  // EvaluateIntegrands' work after Expand: ws.x and ws.data.robot hold y's expansion.
  void EvaluateIntegrandsOfExpanded(OdeWorkspace<double>& ws) const;
  // The event functions from the full state x and its kinematics.
  void EventsFrom(
      const Eigen::VectorXd& x, const Eigen::Vector2d& base_position,
      const std::array<dynamics::ContactKinematics<double>, dynamics::kNumArms>& contact,
      std::span<double> g) const;

  bool reduced_;
  const Scenario& scenario_;
  const dynamics::Model& model_;
  dynamics::StateLayout layout_;
  const CaptureController& controller_;
  const DiscreteState& discrete_;
  Eigen::Vector2d linear_momentum_ = Eigen::Vector2d::Zero();
  double angular_momentum_ = 0.0;
  OdeWorkspace<double> w_;
  Eigen::VectorXd packed_;  // Rhs: the packed derivative
  // QuadratureRhs's evaluation, and where it was made: y without the quadratures, the
  // discrete state and the held command.
  OdeWorkspace<double> quadrature_ws_;
  bool integrands_valid_ = false;
  Eigen::VectorXd integrands_y_;
  DiscreteState integrands_discrete_;
  long peak_reuses_ = 0;
  long event_reuses_ = 0;
  // Where w_ holds EvaluateIntegrands' numbers (EvaluateObservation): anything else writing
  // w_ clears observation_valid_.
  bool observation_valid_ = false;
  Eigen::VectorXd observation_y_;
  DiscreteState observation_discrete_;
  long observation_reuses_ = 0;
  // Where w_.x and w_.data.robot hold ExpandPoint's expansion of expansion_y_: anything
  // else writing them clears expansion_valid_.
  bool expansion_valid_ = false;
  Eigen::VectorXd expansion_y_;
  long expansion_reuses_ = 0;
  dynamics::RobotData<double> events_robot_;
  // The Jacobian's Jet evaluation (large: on the heap).
  struct JetScratch;
  std::unique_ptr<JetScratch> jets_;
  StepObserver* step_observer_ = nullptr;
};

}  // namespace recap::planner::internal
