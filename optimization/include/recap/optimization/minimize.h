// Box-bounded minimisation with optional constraints, behind one interface for two back-ends:
// NLopt (derivative-free, local and global) and Ipopt (interior point, gradients by central
// finite differences unless the problem supplies them).
//
//   OptimizationProblem p;
//   p.lower = {-5, 0};  p.upper = {10, 15};
//   p.evaluate = [](const std::vector<double>& x, std::vector<double>* c) { return f(x); };
//   OptimizerOptions o;  o.algorithm = "direct-l+bobyqa";  o.max_evaluations = 400;
//   OptimizerResult r = Minimize(p, o);        // r.x, r.objective, r.evaluations
//
// Conventions and pitfalls:
// - `evaluate` returns f(x) and fills `constraints` (already sized to the number of
//   constraints) with c_i(x): an inequality holds when c_i <= 0, an equality when c_i = 0.
//   One call gives the objective and every constraint, so a simulation runs once per point:
//   NLopt asks for each constraint separately and the last point is cached.
// - Variables are scaled to [0, 1] inside (NLopt's step sizes and tolerances, Ipopt's finite
//   differences then mean the same in every coordinate); x in and out is unscaled.
// - An exception thrown by `evaluate` never unwinds through NLopt's or Ipopt's C code: the
//   trampoline stores it, forces the solver to stop and Minimize rethrows it.
// - `cancel` (e.g. set by a SIGINT handler) stops the solver at the next evaluation; the best
//   feasible point seen so far is returned with status "cancelled".
// - Stochastic NLopt methods (CRS2, ISRES, MLSL) draw from NLopt's own generator, which
//   Minimize seeds with options.seed before every run, so results are reproducible.
// - Ipopt 3.11 reads no option file (Initialize("")) and uses MUMPS; its gradients here are
//   central differences with step fd_step in scaled units, 2n evaluations per gradient.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace recap::optimization {

enum class ConstraintKind { kInequality, kEquality };  // c(x) <= 0, c(x) = 0

struct OptimizationProblem {
  std::vector<double> lower, upper;  // bounds, finite, lower < upper
  std::vector<ConstraintKind> constraints;
  // f(x); fills (*constraints)[i] = c_i(x) (sized to constraints.size()).
  std::function<double(const std::vector<double>& x, std::vector<double>* constraints)>
      evaluate;
  // Optional exact derivatives (Ipopt only): gradient of f (n) and the constraints' Jacobian
  // (m x n, row-major). Empty: central finite differences of `evaluate`.
  std::function<void(const std::vector<double>& x, std::vector<double>* gradient,
                     std::vector<double>* jacobian)>
      derivatives;
  std::vector<double> start;  // initial point; empty: the centre of the box
};

struct OptimizerOptions {
  // NLopt: "bobyqa", "cobyla", "sbplx", "neldermead", "direct-l", "crs2", "isres",
  // "mlsl" (MLSL-LDS with a BOBYQA local search), a global one followed by a local polish
  // ("direct-l+bobyqa"), or "auto" (direct-l+bobyqa, isres+cobyla with constraints).
  // Ipopt: "ipopt".
  std::string algorithm = "auto";
  int max_evaluations = 200;      // total budget, all stages and finite differences included
  double global_fraction = 0.7;   // share of the budget given to the global stage of "a+b"
  double xtol_rel = 1e-4;         // on the scaled variables
  double ftol_rel = 1e-6;
  double constraint_tol =
      1e-6;  // feasibility tolerance (NLopt constraint tol, Ipopt constr_viol_tol)
  double ipopt_tol = 1e-6;        // Ipopt's convergence tolerance
  int ipopt_max_iterations = 100;
  double fd_step = 1e-3;          // central-difference step on the scaled variables (Ipopt)
  int population = 0;             // CRS2/ISRES population; 0: NLopt's default
  std::uint64_t seed = 1;         // NLopt's generator (CRS2, ISRES, MLSL)
  const std::atomic<bool>* cancel = nullptr;
  std::string Validate() const;   // "" when valid, else which option is out of range
};

struct OptimizerResult {
  std::vector<double> x;
  double objective = 0.0;
  std::vector<double> constraints;
  bool feasible = false;
  int evaluations = 0;
  std::string algorithm;  // as run, e.g. "direct-l+bobyqa"
  std::string status;     // "converged", "budget", "cancelled", "failed: ..." (solver's words)
};

// True for an algorithm name Minimize accepts; `with_constraints` also demands that it
// handles constraints (cobyla, isres, ipopt, "auto" and global+cobyla combinations).
bool IsKnownAlgorithm(const std::string& name, bool with_constraints = false);

// Throws std::invalid_argument for an invalid problem or options (naming what is wrong), and
// rethrows whatever `evaluate` threw.
OptimizerResult Minimize(const OptimizationProblem& problem, const OptimizerOptions& options);

}  // namespace recap::optimization
