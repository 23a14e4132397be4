// The Ipopt back-end of Minimize() (optimizers.h): the scaled problem as an Ipopt TNLP with
// a limited-memory Hessian and gradients by central finite differences (Ipopt 3.11 has no
// finite-difference gradient option, DEPENDENCIES.md pitfall 4). Every TNLP method catches
// what the user's function throws, stores it and returns false; intermediate_callback then
// asks Ipopt to stop, so no exception crosses Ipopt's frames.
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <vector>

#include "backends.h"

namespace recap::optimization::internal {
namespace {

using Ipopt::Index;
using Ipopt::Number;

class ScaledTnlp : public Ipopt::TNLP {
 public:
  ScaledTnlp(ScaledEvaluator& evaluator, std::vector<double> start)
      : e_(evaluator), start_(std::move(start)), n_(evaluator.dimension()),
        m_(evaluator.num_constraints()) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = m_;
    nnz_jac_g = n_ * m_;
    nnz_h_lag = 0;  // limited-memory Hessian
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l,
                       Number* g_u) override {
    for (int i = 0; i < n_; ++i) {
      x_l[i] = 0.0;
      x_u[i] = 1.0;
    }
    for (int j = 0; j < m_; ++j) {
      g_l[j] = e_.problem().constraints[j] == ConstraintKind::kEquality ? 0.0 : -2e19;
      g_u[j] = 0.0;
    }
    return true;
  }

  bool get_starting_point(Index, bool init_x, Number* x, bool, Number*, Number*, Index, bool,
                          Number*) override {
    if (init_x) std::copy(start_.begin(), start_.end(), x);
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    return Guard([&] { obj_value = e_.Objective(x); return std::isfinite(obj_value); });
  }

  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    return Guard([&] {
      if (!Derivatives(x)) return false;
      std::copy(grad_.begin(), grad_.end(), grad_f);
      return true;
    });
  }

  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    return Guard([&] {
      const std::vector<double>& c = e_.Constraints(x);
      std::copy(c.begin(), c.end(), g);
      return std::all_of(c.begin(), c.end(), [](double v) { return std::isfinite(v); });
    });
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* i_row, Index* j_col,
                  Number* values) override {
    if (values == nullptr) {
      for (int j = 0, k = 0; j < m_; ++j)
        for (int i = 0; i < n_; ++i, ++k) {
          i_row[k] = j;
          j_col[k] = i;
        }
      return true;
    }
    return Guard([&] {
      if (!Derivatives(x)) return false;
      std::copy(jac_.begin(), jac_.end(), values);
      return true;
    });
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    return !e_.ShouldStop();
  }

  void finalize_solution(Ipopt::SolverReturn status, Index, const Number*, const Number*,
                         const Number*, Index, const Number*, const Number*, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
  }

  Ipopt::SolverReturn status() const { return status_; }

 private:
  template <typename F>
  bool Guard(F&& f) {
    if (e_.ShouldStop()) return false;
    try {
      return f();
    } catch (...) {
      e_.Store(std::current_exception());
      return false;
    }
  }

  // Gradient of f and Jacobian of c at x by central differences in the scaled variables
  // (one-sided within the box near a bound: the simulation must never see a parameter
  // outside its bounds). Cached for the last x: eval_grad_f and eval_jac_g share it.
  bool Derivatives(const Number* x) {
    if (!deriv_x_.empty() && std::equal(deriv_x_.begin(), deriv_x_.end(), x)) return true;
    grad_.assign(n_, 0.0);
    jac_.assign(static_cast<size_t>(n_) * m_, 0.0);
    if (e_.problem().derivatives) {
      const std::vector<double> xu = e_.Unscale(x);
      std::vector<double> g(n_), jac(static_cast<size_t>(n_) * m_);
      e_.problem().derivatives(xu, &g, &jac);
      for (int i = 0; i < n_; ++i) {
        const double width = e_.problem().upper[i] - e_.problem().lower[i];
        grad_[i] = g[i] * width;
        for (int j = 0; j < m_; ++j) jac_[j * n_ + i] = jac[j * n_ + i] * width;
      }
    } else {
      const double h = e_.options().fd_step;
      std::vector<double> u(x, x + n_);
      for (int i = 0; i < n_; ++i) {
        const double lo = std::max(0.0, x[i] - h), hi = std::min(1.0, x[i] + h);
        u[i] = hi;
        const double f_hi = e_.Objective(u.data());
        const std::vector<double> c_hi = e_.Constraints(u.data());
        u[i] = lo;
        const double f_lo = e_.Objective(u.data());
        const std::vector<double> c_lo = e_.Constraints(u.data());
        u[i] = x[i];
        if (!std::isfinite(f_hi) || !std::isfinite(f_lo)) return false;
        grad_[i] = (f_hi - f_lo) / (hi - lo);
        for (int j = 0; j < m_; ++j) jac_[j * n_ + i] = (c_hi[j] - c_lo[j]) / (hi - lo);
      }
    }
    deriv_x_.assign(x, x + n_);
    return true;
  }

  ScaledEvaluator& e_;
  std::vector<double> start_;
  int n_, m_;
  std::vector<double> deriv_x_, grad_, jac_;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
};

std::string StatusOf(Ipopt::SolverReturn s) {
  switch (s) {
    case Ipopt::SUCCESS:
      return "converged";
    case Ipopt::STOP_AT_ACCEPTABLE_POINT:
      return "converged (acceptable level)";
    case Ipopt::MAXITER_EXCEEDED:
      return "budget (iterations)";
    case Ipopt::USER_REQUESTED_STOP:
      return "stopped";
    case Ipopt::LOCAL_INFEASIBILITY:
      return "failed: locally infeasible";
    case Ipopt::RESTORATION_FAILURE:
      return "failed: restoration failure";
    case Ipopt::ERROR_IN_STEP_COMPUTATION:
      return "failed: error in step computation";
    case Ipopt::INVALID_NUMBER_DETECTED:
      return "failed: invalid number";
    default:
      return "failed: Ipopt status " + std::to_string(static_cast<int>(s));
  }
}

}  // namespace

OptimizerResult MinimizeIpopt(ScaledEvaluator& evaluator, const std::vector<double>& start) {
  const OptimizerOptions& o = evaluator.options();
  Ipopt::SmartPtr<ScaledTnlp> nlp = new ScaledTnlp(evaluator, start);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetStringValue("linear_solver", "mumps");
  app->Options()->SetNumericValue("tol", o.ipopt_tol);
  app->Options()->SetNumericValue("acceptable_tol", std::max(o.ipopt_tol * 100, 1e-6));
  app->Options()->SetNumericValue("constr_viol_tol", o.constraint_tol);
  app->Options()->SetIntegerValue("max_iter", o.ipopt_max_iterations);
  // The simulation must not see a parameter outside its box: no relaxed bounds.
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetStringValue("honor_original_bounds", "yes");
  // "" so that Ipopt does not read ./ipopt.opt from the working directory (pitfall 4).
  const Ipopt::ApplicationReturnStatus init = app->Initialize("");
  OptimizerResult r;
  if (init != Ipopt::Solve_Succeeded) {
    r.status = "failed: Ipopt initialisation";
    return r;
  }
  app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
  r.status = StatusOf(nlp->status());
  // Once the budget is spent every evaluation returns false, which Ipopt reports as a user
  // stop or, inside a line search or gradient, as an invalid number: both mean "budget".
  if (evaluator.BudgetSpent()) r.status = "budget";
  r.evaluations = evaluator.evaluations();
  return r;
}

}  // namespace recap::optimization::internal
