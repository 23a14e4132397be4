// The paper's parameter-free capture controller (MODEL.md 5.1-5.5).
//
// Phases: APPROACH (both tips at the approach velocity) -> IMPACT (any arm in contact:
// both arms hold their joints) -> TRACK(k) (the arm ahead of the target tracks it with the
// law of tracking_law.h, the other keeps its tip still in the inertial frame) -> IMPACT ...
//
// The controller is structurally blind to the target's mass, inertia, friction and contact
// parameters: it is built from the robot (its own body), the target radius and the control
// parameters, and it is fed a ControllerInput with what a real robot measures.
//
// Calling pattern (the simulator does this):
//   CaptureController controller(robot, target_radius, params, ApproachDirection(scenario));
//   ControllerState state;                     // APPROACH, no contact seen yet
//   ... at a located contact onset of arm k:   controller.OnContactStart(k, state)
//   ... at a release (the arms that ended):    controller.OnContactEnd(ended, input, state)
//   ... in TRACK, when |v_t| crosses v_min:    controller.OnTargetSpeedCrossing(above, state)
//   ... whenever a command is needed:          controller.JointRates(state, input, ws, rates)
//                                              controller.ServoTorques(phi_ref, phi, phi_dot,
//                                                                      rates, tau)
// (ApproachDirection is in simulator.h: arm 0's tip towards arm 1's at t = 0.)
#pragma once

#include <Eigen/Core>
#include <array>

#include "recap/dynamics/dynamics.h"
#include "recap/dynamics/model.h"
#include "recap/dynamics/small_ldlt.h"
#include "recap/planner/scenario.h"
#include "recap/planner/tracking_law.h"

namespace recap::planner {

enum class Phase { kApproach = 0, kImpact = 1, kTrack = 2 };
const char* ToString(Phase phase);

struct ControllerState {
  Phase phase = Phase::kApproach;
  int tracking_arm = -1;                      // in TRACK: the arm that tracks the target
  std::array<bool, dynamics::kNumArms> in_contact{false, false};  // the controller's view
  bool predict_path = true;                   // rule 8 decision (MODEL.md 5.3)
  bool first_contact_seen = false;
};

// What the controller receives: the chaser's own kinematics (from encoders and the base
// pose) and the measured target position and velocity. Nothing else. The scalar is a
// template parameter so that the exact Jacobian of the capture ODE differentiates the
// control law itself (planner/src/capture_ode.h); the simulator runs it on doubles.
template <typename S>
struct BasicControllerInput {
  const dynamics::RobotData<S>* chaser = nullptr;  // ForwardKinematics + ComputeMassMatrix done
  dynamics::Vec2<S> target_position = dynamics::Vec2<S>::Zero();
  dynamics::Vec2<S> target_velocity = dynamics::Vec2<S>::Zero();
};
using ControllerInput = BasicControllerInput<double>;

// Scratch of JointRates, allocated once.
template <typename S>
struct BasicControllerWorkspace {
  dynamics::TipJacobians<S> tips;
  Eigen::Matrix<S, 6, 1> task_rates;
  Eigen::Matrix<S, 6, 6> gram;  // J J^T + lambda^2 I (positive definite), then its factor
  Eigen::Matrix<S, 6, 1> gram_inverse_diagonal;
  Eigen::Matrix<S, 6, 1> weights;  // (J J^T + lambda^2 I)^-1 x_d
  std::array<BasicTrackingCommand<S>, dynamics::kNumArms> tracking;
};
using ControllerWorkspace = BasicControllerWorkspace<double>;

class CaptureController {
 public:
  CaptureController(const dynamics::Robot& robot, double target_radius,
                    const ControlParams& params, const Eigen::Vector2d& approach_direction);

  const ControlParams& params() const { return params_; }

  // The task-space command [v_tip_0; omega_0; v_tip_1; omega_1] of the current phase.
  template <typename S>
  void TaskRates(const ControllerState& state, const BasicControllerInput<S>& in,
                 BasicControllerWorkspace<S>& ws) const;
  // phi_dot_d (NumJoints): zero in IMPACT, else the damped least-squares inverse of the
  // generalised Jacobian applied to TaskRates (with momentum compensation if enabled).
  // (The double versions are compiled once, in controller.cc: defined here, they made every
  // file that includes this header instantiate the whole law, about 4 s of compile each.)
  void JointRates(const ControllerState& state, const ControllerInput& in, ControllerWorkspace& ws,
                  Eigen::Ref<Eigen::VectorXd> rates) const;
  template <typename S, typename DerivedRates>
  void JointRatesOf(const ControllerState& state, const BasicControllerInput<S>& in,
                    BasicControllerWorkspace<S>& ws, Eigen::MatrixBase<DerivedRates>& rates) const;
  // tau = Kp (phi_ref - phi) + Kd (phi_dot_d - phi_dot), clipped to +-tau_max.
  void ServoTorques(const Eigen::Ref<const Eigen::VectorXd>& phi_ref,
                    const Eigen::Ref<const Eigen::VectorXd>& phi,
                    const Eigen::Ref<const Eigen::VectorXd>& phi_dot,
                    const Eigen::Ref<const Eigen::VectorXd>& phi_dot_d,
                    Eigen::Ref<Eigen::VectorXd> tau) const;
  template <typename D1, typename D2, typename D3, typename D4, typename DTau>
  void ServoTorquesOf(const Eigen::MatrixBase<D1>& phi_ref, const Eigen::MatrixBase<D2>& phi,
                      const Eigen::MatrixBase<D3>& phi_dot, const Eigen::MatrixBase<D4>& phi_dot_d,
                      Eigen::MatrixBase<DTau>& tau) const;

  // Phase logic at the controller's contact events (MODEL.md 5.2).
  void OnContactStart(int arm, ControllerState& state) const;
  // `ended`: the arms whose contact ended at this event (one or both).
  void OnContactEnd(const std::array<bool, dynamics::kNumArms>& ended, const ControllerInput& in,
                    ControllerState& state) const;
  // Rule 8's decision when the measured speed crosses v_min (only in TRACK).
  void OnTargetSpeedCrossing(bool above, ControllerState& state) const;
  bool TargetIsSlow(const ControllerInput& in) const {
    return in.target_velocity.norm() < params_.v_min;
  }

 private:
  template <typename S>
  BasicTrackingInput<S> MakeTrackingInput(int arm, const BasicControllerInput<S>& in,
                                          bool predict) const;
  void EnterTrack(int arm, const ControllerInput& in, ControllerState& state) const;

  const dynamics::Robot& robot_;
  double target_radius_;
  ControlParams params_;
  // x axis a of the approach frame (MODEL.md 5.1a): unit, from arm 0's tip towards arm 1's at
  // t = 0. The approach velocities and the aim point's e(theta_p) are taken in this frame.
  Eigen::Vector2d approach_direction_;
};

template <typename S>
BasicTrackingInput<S> CaptureController::MakeTrackingInput(int arm,
                                                           const BasicControllerInput<S>& in,
                                                           bool predict) const {
  BasicTrackingInput<S> t;
  t.side = TrackingSide(arm);
  t.tip = in.chaser->tip_position[arm];
  t.target_position = in.target_position;
  t.target_velocity = in.target_velocity;
  t.target_radius = target_radius_;
  t.tip_radius = robot_.arms[arm].tip_radius;
  t.predict_path = predict;
  t.approach_axis = approach_direction_;
  return t;
}

template <typename S>
void CaptureController::TaskRates(const ControllerState& state, const BasicControllerInput<S>& in,
                                  BasicControllerWorkspace<S>& ws) const {
  ws.task_rates.setZero();
  switch (state.phase) {
    case Phase::kApproach:
      // Arm 0 moves along +approach_direction, arm 1 against it (the paper's 1v_h, 2v_h).
      ws.task_rates.template segment<2>(0) =
          (params_.approach_speed * approach_direction_).template cast<S>();
      ws.task_rates.template segment<2>(3) =
          (-params_.approach_speed * approach_direction_).template cast<S>();
      break;
    case Phase::kImpact:
      break;
    case Phase::kTrack: {
      const int k = state.tracking_arm;
      ws.tracking[k] = TrackingLaw(MakeTrackingInput(k, in, state.predict_path), params_);
      ws.task_rates.template segment<2>(3 * k) = ws.tracking[k].velocity;
      break;  // the other arm: tip velocity and link rate zero
    }
  }
}

template <typename S, typename DerivedRates>
void CaptureController::JointRatesOf(const ControllerState& state,
                                     const BasicControllerInput<S>& in,
                                     BasicControllerWorkspace<S>& ws,
                                     Eigen::MatrixBase<DerivedRates>& rates) const {
  if (state.phase == Phase::kImpact) {
    rates.setZero();
    return;
  }
  TaskRates(state, in, ws);
  dynamics::ComputeTipJacobians(robot_, *in.chaser, ws.tips);
  if (params_.momentum_compensation) {
    // x_d - J_b H_b^-1 l_b: l_b is the chaser's momentum conjugate to (x0, y0, theta0).
    const auto& H = in.chaser->mass_matrix;
    const Eigen::Matrix<S, 3, 1> momentum = H.topRows(3) * in.chaser->qd;
    ws.task_rates -= ws.tips.base * (ws.tips.base_inertia_inverse * momentum);
  }
  // Damped least squares: phi_dot = J^T (J J^T + lambda^2 I)^-1 x_d.
  const auto& J = ws.tips.generalized;
  ws.gram.noalias() = J * J.transpose();
  ws.gram.diagonal().array() += S(params_.dls_damping * params_.dls_damping);
  dynamics::LdltInPlace(ws.gram, ws.gram_inverse_diagonal);
  ws.weights = ws.task_rates;
  dynamics::LdltSolveInPlace(ws.gram, ws.gram_inverse_diagonal, ws.weights);
  rates.noalias() = J.transpose() * ws.weights;
}

template <typename D1, typename D2, typename D3, typename D4, typename DTau>
void CaptureController::ServoTorquesOf(const Eigen::MatrixBase<D1>& phi_ref,
                                       const Eigen::MatrixBase<D2>& phi,
                                       const Eigen::MatrixBase<D3>& phi_dot,
                                       const Eigen::MatrixBase<D4>& phi_dot_d,
                                       Eigen::MatrixBase<DTau>& tau) const {
  using S = typename DTau::Scalar;
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const S t = params_.kp * (phi_ref(i) - phi(i)) + params_.kd * (phi_dot_d(i) - phi_dot(i));
    tau(i) =
        t < -params_.tau_max ? S(-params_.tau_max) : (params_.tau_max < t ? S(params_.tau_max) : t);
  }
}

}  // namespace recap::planner
