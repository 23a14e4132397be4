#include "recap/planner/controller.h"

#include <algorithm>

namespace recap::planner {

const char* ToString(Phase phase) {
  switch (phase) {
    case Phase::kApproach:
      return "APPROACH";
    case Phase::kImpact:
      return "IMPACT";
    case Phase::kTrack:
      return "TRACK";
  }
  return "?";
}

CaptureController::CaptureController(const dynamics::Robot& robot, double target_radius,
                                     const ControlParams& params,
                                     const Eigen::Vector2d& approach_direction)
    : robot_(robot),
      target_radius_(target_radius),
      params_(params),
      approach_direction_(approach_direction.normalized()) {}

TrackingInput CaptureController::MakeTrackingInput(int arm, const ControllerInput& in,
                                                   bool predict) const {
  TrackingInput t;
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

void CaptureController::TaskRates(const ControllerState& state, const ControllerInput& in,
                                  ControllerWorkspace& ws) const {
  ws.task_rates.setZero();
  switch (state.phase) {
    case Phase::kApproach:
      // Arm 0 moves along +approach_direction, arm 1 against it (the paper's 1v_h, 2v_h).
      ws.task_rates.segment<2>(0) = params_.approach_speed * approach_direction_;
      ws.task_rates.segment<2>(3) = -params_.approach_speed * approach_direction_;
      break;
    case Phase::kImpact:
      break;
    case Phase::kTrack: {
      const int k = state.tracking_arm;
      ws.tracking[k] = TrackingLaw(MakeTrackingInput(k, in, state.predict_path), params_);
      ws.task_rates.segment<2>(3 * k) = ws.tracking[k].velocity;
      break;  // the other arm: tip velocity and link rate zero
    }
  }
}

void CaptureController::JointRates(const ControllerState& state, const ControllerInput& in,
                                   ControllerWorkspace& ws,
                                   Eigen::Ref<Eigen::VectorXd> rates) const {
  if (state.phase == Phase::kImpact) {
    rates.setZero();
    return;
  }
  TaskRates(state, in, ws);
  dynamics::ComputeTipJacobians(robot_, *in.chaser, ws.tips);
  if (params_.momentum_compensation) {
    // x_d - J_b H_b^-1 l_b: l_b is the chaser's momentum conjugate to (x0, y0, theta0).
    const auto& H = in.chaser->mass_matrix;
    const Eigen::Vector3d momentum = H.topRows(3) * in.chaser->qd;
    ws.task_rates -= ws.tips.base * (ws.tips.base_inertia_inverse * momentum);
  }
  // Damped least squares: phi_dot = J^T (J J^T + lambda^2 I)^-1 x_d.
  const auto& J = ws.tips.generalized;
  ws.gram.noalias() = J * J.transpose();
  ws.gram.diagonal().array() += params_.dls_damping * params_.dls_damping;
  ws.ldlt.compute(ws.gram);
  rates.noalias() = J.transpose() * ws.ldlt.solve(ws.task_rates);
}

void CaptureController::ServoTorques(const Eigen::Ref<const Eigen::VectorXd>& phi_ref,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi_dot,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi_dot_d,
                                     Eigen::Ref<Eigen::VectorXd> tau) const {
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const double t = params_.kp * (phi_ref(i) - phi(i)) + params_.kd * (phi_dot_d(i) - phi_dot(i));
    tau(i) = std::clamp(t, -params_.tau_max, params_.tau_max);
  }
}

void CaptureController::OnContactStart(int arm, ControllerState& state) const {
  state.in_contact[arm] = true;
  const bool both = state.in_contact[0] && state.in_contact[1];
  // Optional reading of the paper's step 1: keep approaching through the first contact.
  if (params_.approach_through_first_contact && state.phase == Phase::kApproach &&
      !state.first_contact_seen && !both) {
    state.first_contact_seen = true;
    return;
  }
  state.first_contact_seen = true;
  state.phase = Phase::kImpact;
  state.tracking_arm = -1;
}

void CaptureController::EnterTrack(int arm, const ControllerInput& in,
                                   ControllerState& state) const {
  state.phase = Phase::kTrack;
  state.tracking_arm = arm;
  state.predict_path = !TargetIsSlow(in);
}

void CaptureController::OnContactEnd(const std::array<bool, dynamics::kNumArms>& ended,
                                     const ControllerInput& in, ControllerState& state) const {
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    if (ended[k]) state.in_contact[k] = false;
  }
  if (state.in_contact[0] || state.in_contact[1]) {
    state.phase = Phase::kImpact;  // the other arm still touches: both keep holding
    state.tracking_arm = -1;
    return;
  }
  if (ended[0] && ended[1]) {
    // Both released at once: the arm ahead of the target's motion tracks it.
    const Eigen::Vector2d& v = in.target_velocity;
    const double ahead0 = (in.chaser->tip_position[0] - in.target_position).dot(v);
    EnterTrack(ahead0 > 0.0 ? 0 : 1, in, state);
    return;
  }
  EnterTrack(ended[0] ? 1 : 0, in, state);
}

void CaptureController::OnTargetSpeedCrossing(bool above, ControllerState& state) const {
  if (state.phase == Phase::kTrack) state.predict_path = above;
}

}  // namespace recap::planner
