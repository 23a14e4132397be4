// Minimize(): validation, the evaluator shared by the back-ends, and the staging of
// "global+local" runs (optimizers.h).
#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "recap/optimization/minimize.h"
#include "backends.h"

namespace recap::optimization {
namespace internal {

ScaledEvaluator::ScaledEvaluator(const OptimizationProblem& problem,
                                 const OptimizerOptions& options)
    : problem_(problem), options_(options) {}

std::vector<double> ScaledEvaluator::Unscale(const double* u) const {
  std::vector<double> x(problem_.lower.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const double ui = std::clamp(u[i], 0.0, 1.0);
    x[i] = problem_.lower[i] + ui * (problem_.upper[i] - problem_.lower[i]);
  }
  return x;
}

std::vector<double> ScaledEvaluator::Scale(const std::vector<double>& x) const {
  std::vector<double> u(x.size());
  for (size_t i = 0; i < x.size(); ++i)
    u[i] = std::clamp((x[i] - problem_.lower[i]) / (problem_.upper[i] - problem_.lower[i]), 0.0,
                      1.0);
  return u;
}

void ScaledEvaluator::EvaluateAt(const double* u) {
  const int n = dimension();
  if (!last_u_.empty() && std::equal(last_u_.begin(), last_u_.end(), u)) return;
  const std::vector<double> x = Unscale(u);
  std::vector<double> c(problem_.constraints.size(), 0.0);
  const double f = problem_.evaluate(x, &c);
  ++evaluations_;
  last_u_.assign(u, u + n);
  last_f_ = f;
  last_c_ = c;
  const double violation = Violation(c);
  const double tol = std::max(options_.constraint_tol, 1e-9) * 10;
  const bool feasible = violation <= tol;
  const bool best_feasible = best_violation_ <= tol;
  const bool better = feasible ? (!best_feasible || f < best_f_) : (!best_feasible &&
                                                                     violation < best_violation_);
  if (std::isfinite(f) && (best_x_.empty() || better)) {
    best_x_ = x;
    best_c_ = c;
    best_f_ = f;
    best_violation_ = violation;
  }
}

double ScaledEvaluator::Violation(const std::vector<double>& c) const {
  double v = 0.0;
  for (size_t i = 0; i < c.size(); ++i) {
    const double ci = problem_.constraints[i] == ConstraintKind::kEquality ? std::abs(c[i])
                                                                           : std::max(c[i], 0.0);
    v = std::max(v, ci);
  }
  return v;
}

double ScaledEvaluator::Objective(const double* u) {
  EvaluateAt(u);
  return last_f_;
}

double ScaledEvaluator::Constraint(const double* u, int i) {
  EvaluateAt(u);
  return last_c_[i];
}

const std::vector<double>& ScaledEvaluator::Constraints(const double* u) {
  EvaluateAt(u);
  return last_c_;
}

bool ScaledEvaluator::Cancelled() const {
  return options_.cancel != nullptr && options_.cancel->load(std::memory_order_relaxed);
}

bool ScaledEvaluator::ShouldStop() const {
  return Cancelled() || BudgetSpent() || static_cast<bool>(error_);
}

OptimizerResult ScaledEvaluator::Best() const {
  OptimizerResult r;
  r.x = best_x_;
  r.objective = best_f_;
  r.constraints = best_c_;
  r.feasible =
      !best_x_.empty() && best_violation_ <= std::max(options_.constraint_tol, 1e-9) * 10;
  r.evaluations = evaluations_;
  return r;
}

}  // namespace internal

std::string OptimizerOptions::Validate() const {
  if (max_evaluations < 1)
    return fmt::format("max_evaluations = {} is out of range: allowed >= 1", max_evaluations);
  if (!(global_fraction > 0 && global_fraction < 1))
    return fmt::format("global_fraction = {} is out of range: allowed > 0 and < 1",
                       global_fraction);
  if (!(xtol_rel >= 0) || !(ftol_rel >= 0) || !(constraint_tol > 0) || !(ipopt_tol > 0))
    return "tolerances must be >= 0 (constraint_tol and ipopt_tol > 0)";
  if (!(fd_step > 0 && fd_step < 0.5))
    return fmt::format("fd_step = {} is out of range: allowed > 0 and < 0.5", fd_step);
  if (ipopt_max_iterations < 1) return "ipopt_max_iterations must be >= 1";
  if (population < 0) return "population must be >= 0";
  return "";
}

namespace {

// "a+b" -> {"a", "b"}; "auto" resolved by whether there are constraints.
std::vector<std::string> Stages(const std::string& algorithm, bool with_constraints) {
  if (algorithm == "auto")
    return with_constraints ? std::vector<std::string>{"isres", "cobyla"}
                            : std::vector<std::string>{"direct-l", "bobyqa"};
  const size_t plus = algorithm.find('+');
  if (plus == std::string::npos) return {algorithm};
  return {algorithm.substr(0, plus), algorithm.substr(plus + 1)};
}

}  // namespace

bool IsKnownAlgorithm(const std::string& name, bool with_constraints) {
  const std::vector<std::string> stages = Stages(name, with_constraints);
  if (stages.size() == 1) {
    if (stages[0] == "ipopt") return true;
    return internal::IsNloptAlgorithm(stages[0]) &&
           (!with_constraints || internal::NloptHandlesConstraints(stages[0]));
  }
  const bool ok = internal::IsNloptAlgorithm(stages[0]) &&
                  internal::IsGlobalNloptAlgorithm(stages[0]) &&
                  internal::IsNloptAlgorithm(stages[1]) &&
                  !internal::IsGlobalNloptAlgorithm(stages[1]) &&
                  stages[1].find('+') == std::string::npos;
  if (!ok) return false;
  // The global stage may ignore constraints only if the polish handles them; then the
  // global stage ranks points by objective alone, so require it to handle them too.
  return !with_constraints || (internal::NloptHandlesConstraints(stages[0]) &&
                               internal::NloptHandlesConstraints(stages[1]));
}

OptimizerResult Minimize(const OptimizationProblem& problem, const OptimizerOptions& options) {
  const size_t n = problem.lower.size();
  if (n == 0 || problem.upper.size() != n)
    throw std::invalid_argument("optimisation problem: lower and upper bounds need one entry "
                                "per variable (at least one)");
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(problem.lower[i]) || !std::isfinite(problem.upper[i]) ||
        !(problem.lower[i] < problem.upper[i]))
      throw std::invalid_argument(fmt::format(
          "optimisation problem: bounds of variable {} are [{}, {}]: need finite lower < upper",
          i, problem.lower[i], problem.upper[i]));
  if (!problem.evaluate) throw std::invalid_argument("optimisation problem: no objective");
  if (!problem.start.empty() && problem.start.size() != n)
    throw std::invalid_argument("optimisation problem: start has the wrong size");
  if (const std::string e = options.Validate(); !e.empty())
    throw std::invalid_argument("optimizer options: " + e);
  const bool with_constraints = !problem.constraints.empty();
  if (!IsKnownAlgorithm(options.algorithm, with_constraints))
    throw std::invalid_argument(fmt::format(
        "algorithm '{}' is not known{}: use bobyqa, cobyla, sbplx, neldermead, direct-l, crs2, "
        "isres, mlsl, a global+local pair (e.g. direct-l+bobyqa), auto or ipopt{}",
        options.algorithm, with_constraints ? " or does not handle constraints" : "",
        with_constraints ? " (with constraints: cobyla, isres, isres+cobyla, auto, ipopt)" : ""));

  internal::ScaledEvaluator evaluator(problem, options);
  std::vector<double> start =
      problem.start.empty() ? std::vector<double>(n, 0.5) : evaluator.Scale(problem.start);
  const std::vector<std::string> stages = Stages(options.algorithm, with_constraints);
  std::string algorithm = stages[0];
  OptimizerResult last;
  if (stages[0] == "ipopt") {
    last = internal::MinimizeIpopt(evaluator, start);
  } else if (stages.size() == 1) {
    last = internal::MinimizeNlopt(evaluator, stages[0], start, options.max_evaluations, 0.25);
  } else {
    algorithm += "+" + stages[1];
    const int global_budget = std::max(
        1, static_cast<int>(std::lround(options.global_fraction * options.max_evaluations)));
    last = internal::MinimizeNlopt(evaluator, stages[0], start, global_budget, 0.25);
    if (!evaluator.ShouldStop() && evaluator.has_best()) {
      // Polish from the best global point with a step that stays in its basin.
      last = internal::MinimizeNlopt(evaluator, stages[1], evaluator.Scale(evaluator.Best().x),
                                     options.max_evaluations, 0.05);
    }
  }
  evaluator.RethrowIfStored();
  OptimizerResult result = evaluator.Best();
  result.algorithm = algorithm;
  result.status = evaluator.Cancelled() ? "cancelled" : last.status;
  return result;
}

}  // namespace recap::optimization
