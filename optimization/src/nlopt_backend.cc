// The NLopt back-end of Minimize() (optimizers.h), on NLopt's C interface so that the
// trampolines below decide what happens to an exception: it is stored, the solver is forced
// to stop, and Minimize rethrows it after nlopt_optimize has returned.
#include <nlopt.h>

#include <fmt/core.h>

#include <cmath>
#include <exception>
#include <map>
#include <memory>
#include <stdexcept>

#include "backends.h"

namespace recap::optimization::internal {
namespace {

struct AlgorithmInfo {
  nlopt_algorithm id;
  bool global;
  bool constraints;
};

const std::map<std::string, AlgorithmInfo>& Algorithms() {
  static const std::map<std::string, AlgorithmInfo> table = {
      {"bobyqa", {NLOPT_LN_BOBYQA, false, false}},
      {"cobyla", {NLOPT_LN_COBYLA, false, true}},
      {"sbplx", {NLOPT_LN_SBPLX, false, false}},
      {"neldermead", {NLOPT_LN_NELDERMEAD, false, false}},
      {"direct-l", {NLOPT_GN_DIRECT_L, true, false}},
      {"crs2", {NLOPT_GN_CRS2_LM, true, false}},
      {"isres", {NLOPT_GN_ISRES, true, true}},
      {"mlsl", {NLOPT_G_MLSL_LDS, true, false}},
  };
  return table;
}

// What the trampolines need: the evaluator, the solver to stop, and this stage's budget.
struct Stage {
  ScaledEvaluator* evaluator;
  nlopt_opt opt;
  int cap;  // stop when the evaluator has made this many evaluations
  int constraint = -1;
};

bool StopNow(const Stage& s) {
  return s.evaluator->ShouldStop() || s.evaluator->evaluations() >= s.cap;
}

double ObjectiveTrampoline(unsigned, const double* u, double* grad, void* data) {
  Stage* s = static_cast<Stage*>(data);
  (void)grad;  // derivative-free algorithms only
  if (StopNow(*s)) {
    nlopt_force_stop(s->opt);
    return HUGE_VAL;
  }
  try {
    const double f = s->evaluator->Objective(u);
    if (StopNow(*s)) nlopt_force_stop(s->opt);
    // A non-finite value would poison the models of BOBYQA/COBYLA: rank it last instead.
    return std::isfinite(f) ? f : 1e300;
  } catch (...) {
    s->evaluator->Store(std::current_exception());
    nlopt_force_stop(s->opt);
    return HUGE_VAL;
  }
}

double ConstraintTrampoline(unsigned, const double* u, double* grad, void* data) {
  Stage* s = static_cast<Stage*>(data);
  (void)grad;
  try {
    const double c = s->evaluator->Constraint(u, s->constraint);
    return std::isfinite(c) ? c : 1e300;
  } catch (...) {
    s->evaluator->Store(std::current_exception());
    nlopt_force_stop(s->opt);
    return HUGE_VAL;
  }
}

std::string StatusOf(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
      return "converged";
    case NLOPT_MAXEVAL_REACHED:
    case NLOPT_MAXTIME_REACHED:
      return "budget";
    case NLOPT_FORCED_STOP:
      return "stopped";
    case NLOPT_ROUNDOFF_LIMITED:
      return "converged (roundoff limited)";
    case NLOPT_OUT_OF_MEMORY:
      return "failed: out of memory";
    case NLOPT_INVALID_ARGS:
      return "failed: invalid arguments";
    default:
      return "failed: " + std::to_string(static_cast<int>(r));
  }
}

using OptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, decltype(&nlopt_destroy)>;

}  // namespace

bool IsNloptAlgorithm(const std::string& name) { return Algorithms().count(name) > 0; }
bool NloptHandlesConstraints(const std::string& name) {
  return IsNloptAlgorithm(name) && Algorithms().at(name).constraints;
}
bool IsGlobalNloptAlgorithm(const std::string& name) {
  return IsNloptAlgorithm(name) && Algorithms().at(name).global;
}

OptimizerResult MinimizeNlopt(ScaledEvaluator& evaluator, const std::string& algorithm,
                              const std::vector<double>& start_scaled, int max_evaluations,
                              double initial_step) {
  const AlgorithmInfo& info = Algorithms().at(algorithm);
  const OptimizerOptions& o = evaluator.options();
  const unsigned n = static_cast<unsigned>(evaluator.dimension());
  OptPtr opt(nlopt_create(info.id, n), &nlopt_destroy);
  if (!opt) throw std::runtime_error("nlopt_create failed for " + algorithm);
  OptPtr local(nullptr, &nlopt_destroy);
  const std::vector<double> zeros(n, 0.0), ones(n, 1.0);
  nlopt_set_lower_bounds(opt.get(), zeros.data());
  nlopt_set_upper_bounds(opt.get(), ones.data());
  const int remaining = max_evaluations - evaluator.evaluations();
  if (remaining <= 0) {
    OptimizerResult r;
    r.status = "budget";
    return r;
  }
  nlopt_set_maxeval(opt.get(), remaining);
  nlopt_set_xtol_rel(opt.get(), o.xtol_rel);
  nlopt_set_ftol_rel(opt.get(), o.ftol_rel);
  if (!info.global) {
    const std::vector<double> step(n, initial_step);
    nlopt_set_initial_step(opt.get(), step.data());
  }
  if (o.population > 0) nlopt_set_population(opt.get(), static_cast<unsigned>(o.population));
  if (info.id == NLOPT_G_MLSL_LDS) {
    local.reset(nlopt_create(NLOPT_LN_BOBYQA, n));
    nlopt_set_xtol_rel(local.get(), o.xtol_rel);
    nlopt_set_ftol_rel(local.get(), o.ftol_rel);
    nlopt_set_local_optimizer(opt.get(), local.get());
  }
  // NLopt's generator is its own (thread-local) state: seed it for every run so that
  // stochastic methods repeat exactly.
  nlopt_srand(static_cast<unsigned long>(o.seed));

  Stage objective{&evaluator, opt.get(), max_evaluations, -1};
  std::vector<Stage> constraints(evaluator.num_constraints(), objective);
  nlopt_set_min_objective(opt.get(), &ObjectiveTrampoline, &objective);
  for (int i = 0; i < evaluator.num_constraints(); ++i) {
    constraints[i].constraint = i;
    const nlopt_result added =
        evaluator.problem().constraints[i] == ConstraintKind::kEquality
            ? nlopt_add_equality_constraint(opt.get(), &ConstraintTrampoline, &constraints[i],
                                            o.constraint_tol)
            : nlopt_add_inequality_constraint(opt.get(), &ConstraintTrampoline, &constraints[i],
                                              o.constraint_tol);
    if (added < 0)
      throw std::invalid_argument(
          fmt::format("NLopt {} does not accept constraints", algorithm));
  }
  std::vector<double> u = start_scaled;
  double f = 0.0;
  const nlopt_result status = nlopt_optimize(opt.get(), u.data(), &f);
  OptimizerResult r;
  r.x = evaluator.Unscale(u.data());
  r.objective = f;
  r.status = StatusOf(status);
  if (status == NLOPT_FORCED_STOP && evaluator.evaluations() >= max_evaluations)
    r.status = "budget";
  r.evaluations = evaluator.evaluations();
  return r;
}

}  // namespace recap::optimization::internal
