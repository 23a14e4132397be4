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

void CaptureController::JointRates(const ControllerState& state, const ControllerInput& in,
                                   ControllerWorkspace& ws,
                                   Eigen::Ref<Eigen::VectorXd> rates) const {
  JointRatesOf(state, in, ws, rates);
}

void CaptureController::ServoTorques(const Eigen::Ref<const Eigen::VectorXd>& phi_ref,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi_dot,
                                     const Eigen::Ref<const Eigen::VectorXd>& phi_dot_d,
                                     Eigen::Ref<Eigen::VectorXd> tau) const {
  ServoTorquesOf(phi_ref, phi, phi_dot, phi_dot_d, tau);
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
