// Cost of the physics of the paper's robot: one state derivative, its parts, and the
// controller's joint-rate law. Run: build/bench/recap_benchmarks --benchmark_filter=Dynamics
#include <benchmark/benchmark.h>

#include <random>

#include "recap/dynamics/paper_model.h"
#include "recap/dynamics/system.h"
#include "recap/planner/controller.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap {
namespace {

struct PaperState {
  PaperState() : model(dynamics::PaperSimulationModel()), data(model.robot) {
    const dynamics::StateLayout L(model.robot);
    x = Eigen::VectorXd::Zero(L.size);
    const auto angles = dynamics::PaperSimulationJointAngles();
    for (int j = 0; j < 3; ++j) {
      x(3 + j) = angles[0][j];
      x(6 + j) = angles[1][j];
    }
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-0.05, 0.05);
    for (int i = L.qd; i < L.qd + L.dof; ++i) x(i) = u(rng);
    dynamics::RobotData<double> d(model.robot);
    dynamics::ForwardKinematics(model.robot, x.head(9), x.segment(9, 9), d);
    // Target touching arm 1's tip by 1 mm.
    x.segment<2>(L.target_position) = d.tip_position[1] - Eigen::Vector2d(0.449, 0.0);
    x(L.target_rate) = 0.17;
    x.segment(L.phi_ref, 6) = x.segment(3, 6);
    xdot.resize(L.size);
    tau = Eigen::VectorXd::Constant(6, 1.0);
    rates = Eigen::VectorXd::Constant(6, 0.01);
  }
  dynamics::Model model;
  dynamics::SystemData<double> data;
  Eigen::VectorXd x, xdot, tau, rates;
};

void BM_DynamicsStateDerivative(benchmark::State& state) {
  PaperState p;
  for (auto _ : state) {
    dynamics::EvaluateSystem(p.model, {false, true}, p.x, p.data);
    dynamics::ComputeStateDerivative(p.model, p.tau, p.rates, p.data, p.xdot);
    benchmark::DoNotOptimize(p.xdot.data());
  }
}
BENCHMARK(BM_DynamicsStateDerivative);

void BM_DynamicsMassMatrix(benchmark::State& state) {
  PaperState p;
  dynamics::RobotData<double> d(p.model.robot);
  for (auto _ : state) {
    dynamics::ForwardKinematics(p.model.robot, p.x.head(9), p.x.segment(9, 9), d);
    dynamics::ComputeMassMatrix(p.model.robot, d);
    benchmark::DoNotOptimize(d.mass_matrix.data());
  }
}
BENCHMARK(BM_DynamicsMassMatrix);

void BM_DynamicsContactForce(benchmark::State& state) {
  PaperState p;
  const Eigen::Vector2d p_t(0.1, 1.2), v_t(0.01, -0.02), p_e(-0.349, 1.2), v_e(0.05, 0.0);
  for (auto _ : state) {
    auto f = dynamics::ComputeContactForce<double>(p.model.contact, 0.35, 0.1, p_t, v_t, 0.17, p_e,
                                                   v_e, 0.0, true);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_DynamicsContactForce);

void BM_ControllerJointRates(benchmark::State& state) {
  PaperState p;
  planner::CaptureController controller(p.model.robot, 0.35, planner::ControlParams{},
                                        Eigen::Vector2d::UnitX());
  planner::ControllerState cs;
  cs.phase = planner::Phase::kTrack;
  cs.tracking_arm = 0;
  planner::ControllerWorkspace ws;
  dynamics::EvaluateSystem(p.model, {false, false}, p.x, p.data);
  const planner::ControllerInput in{&p.data.robot, Eigen::Vector2d(0.02, 1.23),
                                    Eigen::Vector2d(-0.01, 0.002)};
  Eigen::VectorXd rates(6);
  for (auto _ : state) {
    controller.JointRates(cs, in, ws, rates);
    benchmark::DoNotOptimize(rates.data());
  }
}
BENCHMARK(BM_ControllerJointRates);

}  // namespace
}  // namespace recap

namespace recap {
namespace {

// The whole paper-simulation run with CVODE at the default tolerances; the counters give
// the integrator's work, and ns_per_step the cost of one CVODE step with everything in it
// (Newton iterations, difference-quotient Jacobians, event functions, output samples).
void BM_PaperSimulationCvode(benchmark::State& state) {
  const planner::Scenario s = planner::PaperSimulationScenario();
  planner::SimulationOptions o;
  o.record_samples = false;
  planner::RunResult r;
  for (auto _ : state) {
    r = planner::Simulate(s, o);
    benchmark::DoNotOptimize(r.capture_time);
  }
  state.counters["steps"] = static_cast<double>(r.stats.steps);
  state.counters["rhs"] = static_cast<double>(r.stats.rhs_evaluations);
  state.counters["ns_per_step"] = benchmark::Counter(
      static_cast<double>(r.stats.steps) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PaperSimulationCvode)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace recap
