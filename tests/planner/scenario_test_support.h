// What the scenario tests share: source paths, the paper's file, the InputError a call throws,
// the run of a built-in scenario.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "recap/common/units.h"
#include "recap/dynamics/kinematics.h"
#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"

namespace recap::planner::testing_support {

inline constexpr double kDeg = common::kDegToRad;

// The run of a built-in scenario (PaperSimulationScenario, ...), simulated once per test binary
// for every test that reads it.
template <Scenario (*make)()>
const RunResult& SharedRun() {
  static const RunResult run = Simulate(make());
  return run;
}

inline std::string SourcePath(const std::string& relative) {
  return std::string(RECAP_SOURCE_DIR) + "/" + relative;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The two arms of two scenarios compared exactly: mount, tip, every link, start joint angles.
inline void ExpectSameArms(const Scenario& a, const Scenario& b) {
  const dynamics::Robot& ra = a.model.robot;
  const dynamics::Robot& rb = b.model.robot;
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    SCOPED_TRACE("arm " + std::to_string(k + 1));
    EXPECT_EQ(ra.arms[k].mount, rb.arms[k].mount);
    EXPECT_EQ(ra.arms[k].tip_radius, rb.arms[k].tip_radius);
    ASSERT_EQ(ra.arms[k].links.size(), rb.arms[k].links.size());
    for (size_t j = 0; j < ra.arms[k].links.size(); ++j) {
      SCOPED_TRACE("link " + std::to_string(j + 1));
      EXPECT_EQ(ra.arms[k].links[j].length, rb.arms[k].links[j].length);
      EXPECT_EQ(ra.arms[k].links[j].com, rb.arms[k].links[j].com);
      EXPECT_EQ(ra.arms[k].links[j].mass, rb.arms[k].links[j].mass);
      EXPECT_EQ(ra.arms[k].links[j].inertia, rb.arms[k].links[j].inertia);
    }
    EXPECT_EQ(a.initial.joint_angles[k], b.initial.joint_angles[k]);
  }
}

// Every field of a Scenario, compared exactly: a file must reproduce the code bit for bit.
inline void ExpectSameScenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  const dynamics::Robot& ra = a.model.robot;
  const dynamics::Robot& rb = b.model.robot;
  EXPECT_EQ(ra.base.mass, rb.base.mass);
  EXPECT_EQ(ra.base.inertia, rb.base.inertia);
  EXPECT_EQ(ra.base.size, rb.base.size);
  ExpectSameArms(a, b);
  EXPECT_EQ(a.model.target.radius, b.model.target.radius);
  EXPECT_EQ(a.model.target.mass, b.model.target.mass);
  EXPECT_EQ(a.model.target.inertia, b.model.target.inertia);
  const dynamics::Contact& ca = a.model.contact;
  const dynamics::Contact& cb = b.model.contact;
  EXPECT_EQ(ca.law, cb.law);
  EXPECT_EQ(ca.stiffness, cb.stiffness);
  EXPECT_EQ(ca.damping, cb.damping);
  EXPECT_EQ(ca.friction, cb.friction);
  EXPECT_EQ(ca.regularization, cb.regularization);
  EXPECT_EQ(ca.exponent, cb.exponent);
  EXPECT_EQ(ca.hc_damping, cb.hc_damping);

  EXPECT_EQ(a.initial.base_position, b.initial.base_position);
  EXPECT_EQ(a.initial.base_angle, b.initial.base_angle);
  EXPECT_EQ(a.initial.target_offset, b.initial.target_offset);
  EXPECT_EQ(a.initial.target_lateral, b.initial.target_lateral);
  EXPECT_EQ(a.initial.target_angle, b.initial.target_angle);
  EXPECT_EQ(a.initial.target_velocity, b.initial.target_velocity);
  EXPECT_EQ(a.initial.target_spin, b.initial.target_spin);

  const ControlParams& pa = a.control;
  const ControlParams& pb = b.control;
  EXPECT_EQ(pa.theta_p, pb.theta_p);
  EXPECT_EQ(pa.theta_h, pb.theta_h);
  EXPECT_EQ(pa.k_h, pb.k_h);
  EXPECT_EQ(pa.approach_speed, pb.approach_speed);
  EXPECT_EQ(pa.v_max, pb.v_max);
  EXPECT_EQ(pa.v_min, pb.v_min);
  EXPECT_EQ(pa.eta, pb.eta);
  EXPECT_EQ(pa.dls_damping, pb.dls_damping);
  EXPECT_EQ(pa.delta_on, pb.delta_on);
  EXPECT_EQ(pa.momentum_compensation, pb.momentum_compensation);
  EXPECT_EQ(pa.approach_through_first_contact, pb.approach_through_first_contact);
  EXPECT_EQ(pa.kp, pb.kp);
  EXPECT_EQ(pa.kd, pb.kd);
  EXPECT_EQ(pa.tau_max, pb.tau_max);

  EXPECT_EQ(a.sensing.rate_hz, b.sensing.rate_hz);
  EXPECT_EQ(a.sensing.delay, b.sensing.delay);
  EXPECT_EQ(a.sensing.noise_position, b.sensing.noise_position);
  EXPECT_EQ(a.sensing.noise_velocity, b.sensing.noise_velocity);
  EXPECT_EQ(a.sensing.seed, b.sensing.seed);

  EXPECT_EQ(a.capture.v_tol, b.capture.v_tol);
  EXPECT_EQ(a.capture.dwell, b.capture.dwell);
  EXPECT_EQ(a.capture.escape_radius, b.capture.escape_radius);
  EXPECT_EQ(a.capture.singular_tol, b.capture.singular_tol);
  EXPECT_EQ(a.capture.chatter_events, b.capture.chatter_events);
  EXPECT_EQ(a.capture.chatter_window, b.capture.chatter_window);

  EXPECT_EQ(a.run.t_max, b.run.t_max);
  EXPECT_EQ(a.run.output_rate, b.run.output_rate);

  const integrators::IntegratorOptions& ia = a.integrator;
  const integrators::IntegratorOptions& ib = b.integrator;
  EXPECT_EQ(ia.kind, ib.kind);
  EXPECT_EQ(ia.rtol, ib.rtol);
  EXPECT_EQ(ia.atol, ib.atol);
  EXPECT_EQ(ia.max_step, ib.max_step);
  EXPECT_EQ(ia.max_order, ib.max_order);
  EXPECT_EQ(ia.initial_step, ib.initial_step);
  EXPECT_EQ(ia.max_steps, ib.max_steps);
  EXPECT_EQ(ia.rk4_step, ib.rk4_step);
  EXPECT_EQ(ia.event_tolerance, ib.event_tolerance);
}

// The message of the InputError that `f` throws ("" and a test failure if none).
template <typename F>
std::optional<InputError> ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError";
  return std::nullopt;
}

inline ScenarioDocument PaperSimulationFile() {
  return ScenarioDocument::FromFile(SourcePath("scenarios/paper-simulation.toml"));
}

// The target's start as scenario.h defines it, derived here from the tips independently.
inline Eigen::Vector2d TargetStart(const Scenario& s, std::array<Eigen::Vector2d, 2>* tips) {
  const dynamics::Robot& robot = s.model.robot;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(robot.Dof());
  q << s.initial.base_position, s.initial.base_angle,
      Eigen::Map<const Eigen::VectorXd>(s.initial.joint_angles[0].data(), robot.NumLinks(0)),
      Eigen::Map<const Eigen::VectorXd>(s.initial.joint_angles[1].data(), robot.NumLinks(1));
  dynamics::RobotData<double> data(robot);
  dynamics::ForwardKinematics(robot, q, Eigen::VectorXd::Zero(robot.Dof()), data);
  *tips = {data.tip_position[0], data.tip_position[1]};
  const Eigen::Vector2d u = (data.tip_position[1] - data.tip_position[0]).normalized();
  const Eigen::Vector2d lateral(-u.y(), u.x());
  return 0.5 * (data.tip_position[0] + data.tip_position[1]) + s.initial.target_offset * u +
         s.initial.target_lateral * lateral;
}


}  // namespace recap::planner::testing_support
