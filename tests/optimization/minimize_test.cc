// The optimiser back-ends on problems with known optima (NLopt's testopt style): Branin's
// three global minima for the global methods, a constrained quadratic with a closed-form
// solution, and Hock-Schittkowski 71 (f* = 17.0140173) for COBYLA, ISRES and Ipopt.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "recap/optimization/minimize.h"

namespace recap::optimization {
namespace {

// Branin-Hoo on [-5, 10] x [0, 15]: f* = 10 (1 - 1/(8 pi)) + ... = 0.397887 at (-pi, 12.275),
// (pi, 2.275), (9.42478, 2.475).
double Branin(const std::vector<double>& x) {
  const double a = 1, b = 5.1 / (4 * M_PI * M_PI), c = 5 / M_PI, r = 6, s = 10,
               t = 1 / (8 * M_PI);
  const double u = x[1] - b * x[0] * x[0] + c * x[0] - r;
  return a * u * u + s * (1 - t) * std::cos(x[0]) + s;
}
constexpr double kBraninMin = 0.397887357729738;

double DistanceToBraninMinimum(const std::vector<double>& x) {
  const double minima[3][2] = {{-M_PI, 12.275}, {M_PI, 2.275}, {9.42477796, 2.475}};
  double d = INFINITY;
  for (const auto& m : minima) d = std::min(d, std::hypot(x[0] - m[0], x[1] - m[1]));
  return d;
}

OptimizationProblem BraninProblem() {
  OptimizationProblem p;
  p.lower = {-5, 0};
  p.upper = {10, 15};
  p.evaluate = [](const std::vector<double>& x, std::vector<double>*) { return Branin(x); };
  return p;
}

class GlobalNloptOnBranin : public ::testing::TestWithParam<const char*> {};

TEST_P(GlobalNloptOnBranin, FindsOneOfTheThreeGlobalMinima) {
  OptimizerOptions o;
  o.algorithm = GetParam();
  o.max_evaluations = 3000;
  o.xtol_rel = 1e-8;
  o.ftol_rel = 1e-10;
  const OptimizerResult r = Minimize(BraninProblem(), o);
  EXPECT_NEAR(r.objective, kBraninMin, 1e-4) << r.status;
  EXPECT_LT(DistanceToBraninMinimum(r.x), 1e-2);
  EXPECT_LE(r.evaluations, o.max_evaluations);
  EXPECT_EQ(r.algorithm, std::string(GetParam()) == "auto" ? "direct-l+bobyqa" : GetParam());
}

INSTANTIATE_TEST_SUITE_P(Algorithms, GlobalNloptOnBranin,
                         ::testing::Values("auto", "direct-l+bobyqa", "crs2+sbplx",
                                           "mlsl", "isres+neldermead"));

TEST(LocalNlopt, ConvergesToTheNearestBraninMinimumFromNearby) {
  for (const char* algorithm : {"bobyqa", "cobyla", "sbplx", "neldermead"}) {
    OptimizationProblem p = BraninProblem();
    p.start = {2.5, 3.0};  // in the basin of (pi, 2.275)
    OptimizerOptions o;
    o.algorithm = algorithm;
    o.max_evaluations = 2000;
    o.xtol_rel = 1e-8;
    const OptimizerResult r = Minimize(p, o);
    EXPECT_NEAR(r.objective, kBraninMin, 1e-5) << algorithm;
    EXPECT_NEAR(r.x[0], M_PI, 1e-2) << algorithm;
    EXPECT_NEAR(r.x[1], 2.275, 1e-2) << algorithm;
  }
}

// min (x-2)^2 + (y-1)^2 subject to x + y <= 2 on [-5, 5]^2: the unconstrained minimum is
// infeasible; the solution is its projection onto the line, (1.5, 0.5), f* = 0.5.
OptimizationProblem ConstrainedQuadratic() {
  OptimizationProblem p;
  p.lower = {-5, -5};
  p.upper = {5, 5};
  p.constraints = {ConstraintKind::kInequality};
  p.evaluate = [](const std::vector<double>& x, std::vector<double>* c) {
    (*c)[0] = x[0] + x[1] - 2;
    return (x[0] - 2) * (x[0] - 2) + (x[1] - 1) * (x[1] - 1);
  };
  return p;
}

// HS071: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1 x2 x3 x4 >= 25, sum x_i^2 = 40, 1 <= x <= 5;
// x* = (1, 4.7429994, 3.8211503, 1.3794082), f* = 17.0140173.
OptimizationProblem Hs071(bool exact_derivatives) {
  OptimizationProblem p;
  p.lower = {1, 1, 1, 1};
  p.upper = {5, 5, 5, 5};
  p.start = {1, 5, 5, 1};
  p.constraints = {ConstraintKind::kInequality, ConstraintKind::kEquality};
  p.evaluate = [](const std::vector<double>& x, std::vector<double>* c) {
    (*c)[0] = 25 - x[0] * x[1] * x[2] * x[3];
    (*c)[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] - 40;
    return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
  };
  if (exact_derivatives)
    p.derivatives = [](const std::vector<double>& x, std::vector<double>* g,
                       std::vector<double>* j) {
      *g = {x[3] * (2 * x[0] + x[1] + x[2]), x[0] * x[3], x[0] * x[3] + 1,
            x[0] * (x[0] + x[1] + x[2])};
      *j = {-x[1] * x[2] * x[3], -x[0] * x[2] * x[3], -x[0] * x[1] * x[3], -x[0] * x[1] * x[2],
            2 * x[0],           2 * x[1],           2 * x[2],           2 * x[3]};
    };
  return p;
}
constexpr double kHs071Min = 17.0140173;
const std::vector<double> kHs071X = {1.0, 4.7429994, 3.8211503, 1.3794082};

TEST(ConstrainedOptimizers, SolveTheConstrainedQuadratic) {
  struct Case {
    const char* algorithm;
    int budget;
    double tol;
  };
  // COBYLA alone creeps along the active constraint: a looser tolerance.
  for (const Case& c : {Case{"cobyla", 500, 4e-4}, Case{"isres", 6000, 2e-2},
                        Case{"isres+cobyla", 1500, 1e-4}, Case{"auto", 1500, 1e-4},
                        Case{"ipopt", 500, 1e-5}}) {
    OptimizerOptions o;
    o.algorithm = c.algorithm;
    o.max_evaluations = c.budget;
    o.xtol_rel = 1e-8;
    o.ftol_rel = 1e-12;
    const OptimizerResult r = Minimize(ConstrainedQuadratic(), o);
    EXPECT_TRUE(r.feasible) << c.algorithm;
    EXPECT_NEAR(r.objective, 0.5, c.tol * 10) << c.algorithm << " " << r.status;
    EXPECT_NEAR(r.x[0], 1.5, std::sqrt(c.tol)) << c.algorithm;
    EXPECT_NEAR(r.x[1], 0.5, std::sqrt(c.tol)) << c.algorithm;
  }
}

TEST(ConstrainedOptimizers, SolveHs071) {
  struct Case {
    const char* algorithm;
    bool exact;
    int budget;
    double f_tol, x_tol;
  };
  for (const Case& c : {Case{"ipopt", true, 1000, 1e-6, 1e-4},
                        Case{"ipopt", false, 2000, 1e-5, 1e-3},
                        Case{"cobyla", false, 3000, 1e-4, 1e-2},
                        Case{"isres+cobyla", false, 8000, 1e-4, 1e-2}}) {
    OptimizerOptions o;
    o.algorithm = c.algorithm;
    o.max_evaluations = c.budget;
    o.xtol_rel = 1e-10;
    o.ftol_rel = 1e-12;
    o.constraint_tol = 1e-8;
    o.ipopt_tol = 1e-9;
    o.fd_step = 1e-6;
    const OptimizerResult r = Minimize(Hs071(c.exact), o);
    const std::string label = std::string(c.algorithm) + (c.exact ? " exact" : " fd");
    EXPECT_TRUE(r.feasible) << label;
    EXPECT_NEAR(r.objective, kHs071Min, c.f_tol * kHs071Min) << label << " " << r.status;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.x[i], kHs071X[i], c.x_tol) << label << " x" << i;
  }
}

TEST(Optimizers, RejectAlgorithmsThatIgnoreConstraints) {
  OptimizerOptions o;
  for (const char* algorithm :
       {"bobyqa", "direct-l", "direct-l+bobyqa", "nonsense", "sbplx+isres"}) {
    o.algorithm = algorithm;
    EXPECT_THROW(Minimize(ConstrainedQuadratic(), o), std::invalid_argument) << algorithm;
  }
}

TEST(Optimizers, RethrowWhatTheObjectiveThrowsAfterTheSolverStops) {
  for (const char* algorithm : {"bobyqa", "direct-l+bobyqa", "mlsl", "cobyla", "ipopt"}) {
    OptimizationProblem p = BraninProblem();
    int calls = 0;
    p.evaluate = [&](const std::vector<double>& x, std::vector<double>*) {
      if (++calls == 5) throw std::runtime_error("simulation exploded");
      return Branin(x);
    };
    OptimizerOptions o;
    o.algorithm = algorithm;
    EXPECT_THROW(
        {
          try {
            Minimize(p, o);
          } catch (const std::runtime_error& e) {
            EXPECT_STREQ(e.what(), "simulation exploded");
            throw;
          }
        },
        std::runtime_error)
        << algorithm;
    EXPECT_EQ(calls, 5) << algorithm << ": the solver went on after the exception";
  }
}

TEST(Optimizers, StopWhenCancelledAndKeepTheBestPoint) {
  std::atomic<bool> cancel{false};
  OptimizationProblem p = BraninProblem();
  int calls = 0;
  p.evaluate = [&](const std::vector<double>& x, std::vector<double>*) {
    if (++calls == 30) cancel = true;
    return Branin(x);
  };
  OptimizerOptions o;
  o.cancel = &cancel;
  o.max_evaluations = 1000;
  const OptimizerResult r = Minimize(p, o);
  EXPECT_EQ(r.status, "cancelled");
  EXPECT_EQ(r.evaluations, 30);
  EXPECT_EQ(r.x.size(), 2u);
  EXPECT_NEAR(r.objective, Branin(r.x), 1e-12);
}

TEST(Optimizers, StochasticMethodsRepeatExactlyWithTheSameSeed) {
  OptimizerOptions o;
  o.algorithm = "crs2";
  o.max_evaluations = 300;
  o.seed = 7;
  const OptimizerResult a = Minimize(BraninProblem(), o);
  const OptimizerResult b = Minimize(BraninProblem(), o);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

}  // namespace
}  // namespace recap::optimization
