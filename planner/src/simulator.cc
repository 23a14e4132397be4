// The simulator's entry points around one run (capture_run.h): the initial state, the
// integration-error estimate against a tighter reference, the cost of one right-hand side.
#include "recap/planner/simulator.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include "capture_ode.h"
#include "capture_run.h"
#include "recap/dynamics/system.h"

namespace recap::planner {

using dynamics::kNumArms;
using Vec = Eigen::VectorXd;
using internal::AsSpan;
using internal::CaptureOde;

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

}  // namespace

Eigen::Vector2d ApproachDirection(const Scenario& s) {
  const auto tips = InitialGeometry(s).tips;
  return (tips[1] - tips[0]).normalized();
}

Eigen::VectorXd InitialStateVector(const Scenario& s) {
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

Scenario ErrorEstimateReference(const Scenario& scenario, const RunResult& run) {
  Scenario reference = scenario;
  reference.contact_scaled_tolerances = false;  // run.rtol/atol already carry the scaling
  // A hundredth of the tolerances, but not below rtol 1e-12: nearer to round-off the
  // reference's own error is no longer small (its t_c wandered by 0.3 s at K_n = 1e6 N/m).
  const double factor = std::max(0.01, std::min(1.0, 1e-12 / run.rtol));
  reference.integrator.rtol = run.rtol * factor;
  reference.integrator.atol = run.atol * factor;
  return reference;
}

ErrorEstimate EstimateIntegrationError(const Scenario& scenario, const RunResult& run,
                                       const SimulationOptions& options) {
  const Scenario reference = ErrorEstimateReference(scenario, run);
  SimulationOptions o = options;
  o.record_samples = false;
  const RunResult ref = Simulate(reference, o);
  ErrorEstimate e;
  e.reference_rtol = reference.integrator.rtol;
  e.reference_atol = reference.integrator.atol;
  e.same_outcome = ref.outcome == run.outcome;
  e.reference_outcome = ref.outcome;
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
  const internal::DiscreteState discrete(s.model.robot.NumJoints());
  CaptureOde ode(s, controller, Formulation::kMomentum, discrete);
  const dynamics::StateLayout L(s.model.robot);
  Vec x0 = Vec::Zero(ode.FullSize());
  x0.head(L.size) = InitialStateVector(s);
  {
    dynamics::SystemData<double> initial(s.model.robot);
    dynamics::EvaluateSystem(s.model, discrete.force_active, x0.head(L.size), initial);
    const auto b = dynamics::ComputeBalance(s.model, initial);
    ode.SetConservedMomentum(b.linear_momentum, b.angular_momentum);
  }
  Vec y, ydot(ode.Size());
  ode.Compress(x0, y);
  // What CVODE's Newton iteration sees: the quadratures are integrated apart.
  const int unknowns = ode.Size() - ode.NumQuadratures();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(unknowns, unknowns);
  OdeCost cost;
  cost.size = unknowns;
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
  internal::Run run(scenario, options);
  return run.Execute();
}

}  // namespace recap::planner
