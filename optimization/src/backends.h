// Shared machinery of the optimiser back-ends (recap/optimization/minimize.h): the scaled
// evaluator that counts evaluations, caches the last point, keeps the best point, honours
// the budget and the cancel flag, and holds an exception thrown by the user's function until
// the C solver has returned.
#pragma once

#include <exception>
#include <limits>
#include <string>
#include <vector>

#include "recap/optimization/minimize.h"

namespace recap::optimization::internal {

class ScaledEvaluator {
 public:
  ScaledEvaluator(const OptimizationProblem& problem, const OptimizerOptions& options);

  int dimension() const { return static_cast<int>(problem_.lower.size()); }
  int num_constraints() const { return static_cast<int>(problem_.constraints.size()); }
  const OptimizationProblem& problem() const { return problem_; }
  const OptimizerOptions& options() const { return options_; }

  // Unscaled point of scaled u (clamped to [0, 1]) and back.
  std::vector<double> Unscale(const double* u) const;
  std::vector<double> Scale(const std::vector<double>& x) const;

  // f and c at scaled u; evaluates only when u differs from the last point. Throws whatever
  // the user's function throws (callers catch, Store() and stop the solver).
  double Objective(const double* u);
  double Constraint(const double* u, int i);
  const std::vector<double>& Constraints(const double* u);

  // True when the solver should stop now: cancelled, budget spent or an exception stored.
  bool ShouldStop() const;
  bool Cancelled() const;
  bool BudgetSpent() const { return evaluations_ >= options_.max_evaluations; }
  int evaluations() const { return evaluations_; }

  void Store(std::exception_ptr e) {
    if (!error_) error_ = e;
  }
  void RethrowIfStored() const {
    if (error_) std::rethrow_exception(error_);
  }

  // The best point so far: the lowest objective among feasible points, else the smallest
  // constraint violation. Empty x when nothing was evaluated.
  bool has_best() const { return !best_x_.empty(); }
  OptimizerResult Best() const;
  double Violation(const std::vector<double>& c) const;

 private:
  void EvaluateAt(const double* u);

  const OptimizationProblem& problem_;
  const OptimizerOptions& options_;
  int evaluations_ = 0;
  std::vector<double> last_u_, last_c_;
  double last_f_ = 0.0;
  std::vector<double> best_x_, best_c_;
  double best_f_ = std::numeric_limits<double>::infinity();
  double best_violation_ = std::numeric_limits<double>::infinity();
  std::exception_ptr error_;
};

// The back-ends. `algorithm` is one stage's name (no "+").
OptimizerResult MinimizeNlopt(ScaledEvaluator& evaluator, const std::string& algorithm,
                              const std::vector<double>& start_scaled, int max_evaluations,
                              double initial_step);
OptimizerResult MinimizeIpopt(ScaledEvaluator& evaluator, const std::vector<double>& start_scaled);

bool IsNloptAlgorithm(const std::string& name);
bool NloptHandlesConstraints(const std::string& name);
bool IsGlobalNloptAlgorithm(const std::string& name);

}  // namespace recap::optimization::internal
