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

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>

#include "recap/dynamics/dynamics.h"
#include "recap/dynamics/model.h"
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
// pose) and the measured target position and velocity. Nothing else.
struct ControllerInput {
  const dynamics::RobotData<double>* chaser = nullptr;  // ForwardKinematics + ComputeMassMatrix done
  Eigen::Vector2d target_position = Eigen::Vector2d::Zero();
  Eigen::Vector2d target_velocity = Eigen::Vector2d::Zero();
};

// Scratch of JointRates, allocated once.
struct ControllerWorkspace {
  dynamics::TipJacobians<double> tips;
  Eigen::Matrix<double, 6, 1> task_rates;
  Eigen::Matrix<double, 6, 6> gram;
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt;
  std::array<TrackingCommand, dynamics::kNumArms> tracking;
};

class CaptureController {
 public:
  CaptureController(const dynamics::Robot& robot, double target_radius,
                    const ControlParams& params, const Eigen::Vector2d& approach_direction);

  const ControlParams& params() const { return params_; }

  // The task-space command [v_tip_0; omega_0; v_tip_1; omega_1] of the current phase.
  void TaskRates(const ControllerState& state, const ControllerInput& in,
                 ControllerWorkspace& ws) const;
  // phi_dot_d (NumJoints): zero in IMPACT, else the damped least-squares inverse of the
  // generalised Jacobian applied to TaskRates (with momentum compensation if enabled).
  void JointRates(const ControllerState& state, const ControllerInput& in, ControllerWorkspace& ws,
                  Eigen::Ref<Eigen::VectorXd> rates) const;
  // tau = Kp (phi_ref - phi) + Kd (phi_dot_d - phi_dot), clipped to +-tau_max.
  void ServoTorques(const Eigen::Ref<const Eigen::VectorXd>& phi_ref,
                    const Eigen::Ref<const Eigen::VectorXd>& phi,
                    const Eigen::Ref<const Eigen::VectorXd>& phi_dot,
                    const Eigen::Ref<const Eigen::VectorXd>& phi_dot_d,
                    Eigen::Ref<Eigen::VectorXd> tau) const;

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
  TrackingInput MakeTrackingInput(int arm, const ControllerInput& in, bool predict) const;
  void EnterTrack(int arm, const ControllerInput& in, ControllerState& state) const;

  const dynamics::Robot& robot_;
  double target_radius_;
  ControlParams params_;
  // x axis a of the approach frame (MODEL.md 5.1a): unit, from arm 0's tip towards arm 1's at
  // t = 0. The approach velocities and the aim point's e(theta_p) are taken in this frame.
  Eigen::Vector2d approach_direction_;
};

}  // namespace recap::planner
