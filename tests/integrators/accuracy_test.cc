// Accuracy: convergence at each integrator's order on a problem with a closed form, a stiff
// problem that only BDF solves in few steps, and CVODE's use of a system's own Jacobian.
#include <array>
#include <stdexcept>
#include <utility>
#include <vector>

#include "integrator_test_support.h"

namespace recap::integrators::test {
namespace {

TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

// ---------------------------------------------------------------------------------------------
// Convergence.

TYPED_TEST(IntegratorTest, ConvergesOnHarmonicOscillatorAtItsOrder) {
  if constexpr (TypeParam::kFixedStep) {
    // Halving h divides the global error of an order-p method by 2^p.
    std::vector<double> errors;
    for (double h : {0.04, 0.02, 0.01, 0.005}) {
      errors.push_back(OscillatorError(TypeParam::WithStep(h)));
    }
    for (std::size_t k = 1; k < errors.size(); ++k) {
      const double order = std::log2(errors[k - 1] / errors[k]);
      std::cout << "[convergence] " << TypeParam::kName << " error " << errors[k]
                << " measured order " << order << "\n";
      EXPECT_GT(order, 3.7);
      EXPECT_LT(order, 4.3);
    }
  } else {
    // Tolerance proportionality: the global error follows rtol with slope near 1.
    const double e6 = OscillatorError(TypeParam::WithTolerance(1e-6));
    const double e8 = OscillatorError(TypeParam::WithTolerance(1e-8));
    const double e10 = OscillatorError(TypeParam::WithTolerance(1e-10));
    const double e12 = OscillatorError(TypeParam::WithTolerance(1e-12));
    const double slope = std::log10(e6 / e10) / 4.0;
    std::cout << "[convergence] " << TypeParam::kName << " errors at rtol 1e-6, 1e-8, 1e-10, "
              << "1e-12: " << e6 << " " << e8 << " " << e10 << " " << e12 << "; slope " << slope
              << "\n";
    EXPECT_GT(e6, e8);
    EXPECT_GT(e8, e10);
    EXPECT_GT(e10, e12);
    EXPECT_LT(e10 * 100.0, e6);
    EXPECT_GT(slope, 0.6);
    EXPECT_LT(slope, 1.4);
    // A global error some 10-100 times rtol is normal for five periods of oscillation.
    EXPECT_LT(e12, 1e-8);
  }
}

// ---------------------------------------------------------------------------------------------
// Stiffness.

TYPED_TEST(IntegratorTest, SolvesStiffRobertsonKineticsAndOnlyBdfDoesSoInFewSteps) {
  Robertson system;
  const long steps = RobertsonSteps(TypeParam::Stiff(), system);
  Robertson reference_system;
  const long bdf_steps = RobertsonSteps(CvodeTraits::Stiff(), reference_system);
  std::cout << "[stiff] Robertson to t = 40: " << TypeParam::kName << " " << steps
            << " steps, CVODE BDF " << bdf_steps << " steps\n";
  this->RecordProperty("robertson_steps", static_cast<int>(steps));
  if constexpr (TypeParam::kKind == IntegratorKind::kCvodeBdf) {
    EXPECT_LT(steps, 500);
  } else {
    EXPECT_GT(steps, 10 * bdf_steps);  // explicit methods are held back by stability
  }
}

// ---------------------------------------------------------------------------------------------
// CVODE only: the analytic Jacobian.

TEST(CvodeJacobianTest, RobertsonJacobianMatchesFiniteDifferences) {
  Robertson system(true);
  const double y[3] = {0.7, 2e-5, 0.3};
  Eigen::MatrixXd J(3, 3);
  ASSERT_EQ(system.Jacobian(0.0, y, J), 0);
  double f0[3], f1[3];
  system.Rhs(0.0, y, f0);
  for (int j = 0; j < 3; ++j) {
    double yp[3] = {y[0], y[1], y[2]};
    const double h = 1e-7 * std::max(std::abs(y[j]), 1e-6);
    yp[j] += h;
    system.Rhs(0.0, yp, f1);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR((f1[i] - f0[i]) / h, J(i, j), 1e-5 * std::max(1.0, std::abs(J(i, j))))
          << "J(" << i << ", " << j << ")";
    }
  }
}

TEST(CvodeJacobianTest, AnalyticJacobianReplacesDifferenceQuotients) {
  Robertson dq_system(false), analytic_system(true);
  auto dq = MakeIntegrator(CvodeTraits::Stiff());
  auto analytic = MakeIntegrator(CvodeTraits::Stiff());
  const double y0[3] = {1.0, 0.0, 0.0};
  dq->Initialize(dq_system, 0.0, y0);
  analytic->Initialize(analytic_system, 0.0, y0);
  ASSERT_EQ(dq->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  ASSERT_EQ(analytic->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(dq->State()[i], analytic->State()[i], 1e-6);
  EXPECT_EQ(dq_system.jacobian_calls, 0);
  EXPECT_GT(dq->Stats().jacobian_evaluations, 0);  // difference-quotient Jacobians
  EXPECT_GT(analytic_system.jacobian_calls, 0);
  EXPECT_EQ(analytic->Stats().jacobian_evaluations, analytic_system.jacobian_calls);
  // Rhs calls made for difference quotients are counted as evaluations too.
  EXPECT_EQ(dq->Stats().rhs_evaluations, dq_system.rhs_calls);
  EXPECT_EQ(analytic->Stats().rhs_evaluations, analytic_system.rhs_calls);
  std::cout << "[jacobian] Robertson with difference quotients: " << dq->Stats().steps << " steps, "
            << dq->Stats().rhs_evaluations << " rhs, " << dq->Stats().jacobian_evaluations
            << " jacobians; analytic: " << analytic->Stats().steps << " steps, "
            << analytic->Stats().rhs_evaluations << " rhs, "
            << analytic->Stats().jacobian_evaluations << " jacobians\n";
}

// Three masses on springs with stiff dampers, q'' = -K q - C q' (positions first, then
// velocities): declaring the pairs (q_i, v_i) lets CVODE's linear solver eliminate the
// position rows. The solution is the one without the declaration, to the tolerances.
class DampedChain : public OdeSystem {
 public:
  explicit DampedChain(bool declare) : declare_(declare) {}
  int Size() const override { return 6; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    for (int i = 0; i < 3; ++i) xdot[i] = x[3 + i];
    for (int i = 0; i < 3; ++i) {
      const double left = i > 0 ? x[i - 1] : 0.0, right = i < 2 ? x[i + 1] : 0.0;
      const double vleft = i > 0 ? x[3 + i - 1] : 0.0, vright = i < 2 ? x[3 + i + 1] : 0.0;
      xdot[3 + i] = -100.0 * (2 * x[i] - left - right) - 500.0 * (2 * x[3 + i] - vleft - vright);
    }
    return 0;
  }
  std::vector<KinematicPair> KinematicPairs() const override {
    if (!declare_) return {};
    return {{0, 3}, {1, 4}, {2, 5}};
  }

 private:
  bool declare_;
};

TEST(CvodeKinematicPairsTest, EliminatedPositionRowsGiveTheSameSolution) {
  DampedChain plain(false), declared(true);
  auto a = MakeIntegrator(CvodeTraits::Stiff());
  auto b = MakeIntegrator(CvodeTraits::Stiff());
  const double y0[6] = {0.1, -0.2, 0.05, 1.0, 0.0, -1.0};
  a->Initialize(plain, 0.0, y0);
  b->Initialize(declared, 0.0, y0);
  ASSERT_EQ(a->Advance(2.0, 2.0).status, AdvanceStatus::kOk);
  ASSERT_EQ(b->Advance(2.0, 2.0).status, AdvanceStatus::kOk);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(a->State()[i], b->State()[i], 1e-7) << i;
  // Stiff (damping rates up to 2000 1/s): the Newton iterations converge as well.
  EXPECT_LE(b->Stats().steps, a->Stats().steps * 11 / 10);
}

class BadPairs : public DampedChain {
 public:
  explicit BadPairs(std::vector<KinematicPair> pairs)
      : DampedChain(true), pairs_(std::move(pairs)) {}
  std::vector<KinematicPair> KinematicPairs() const override { return pairs_; }

 private:
  std::vector<KinematicPair> pairs_;
};

TEST(CvodeKinematicPairsTest, PairsOutsideTheSystemOrChainedAreRefused) {
  const double y0[6] = {0.1, -0.2, 0.05, 1.0, 0.0, -1.0};
  for (const std::vector<OdeSystem::KinematicPair>& pairs :
       {std::vector<OdeSystem::KinematicPair>{{0, 6}}, {{0, 0}}, {{0, 3}, {0, 4}},
        {{0, 3}, {3, 4}}}) {
    BadPairs system(pairs);
    auto integrator = MakeIntegrator(CvodeTraits::Stiff());
    EXPECT_THROW(integrator->Initialize(system, 0.0, y0), std::invalid_argument);
  }
}

// Keeping the Jacobian longer (IntegratorOptions::max_steps_between_jacobians) reaches CVODE:
// fewer Jacobians, and the solution still within the tolerances of Robertson's reference
// values at t = 40 (y1 = 0.7158271, y2 = 9.185535e-6, y3 = 0.2841637; Hairer and Wanner).
TEST(CvodeJacobianTest, OlderJacobiansAreFewerForAsAccurateASolution) {
  const std::array<double, 3> reference = {0.7158271, 9.185535e-6, 0.2841637};
  Robertson fresh_system(true), kept_system(true);
  IntegratorOptions kept_options = CvodeTraits::Stiff();
  kept_options.max_steps_between_jacobians = 400;
  auto fresh = MakeIntegrator(CvodeTraits::Stiff());
  auto kept = MakeIntegrator(kept_options);
  const double y0[3] = {1.0, 0.0, 0.0};
  fresh->Initialize(fresh_system, 0.0, y0);
  kept->Initialize(kept_system, 0.0, y0);
  ASSERT_EQ(fresh->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  ASSERT_EQ(kept->Advance(40.0, 40.0).status, AdvanceStatus::kOk);
  for (int i = 0; i < 3; ++i) {
    // What Stiff()'s tolerances give (fresh Jacobians: 3e-5 relative on y3, 2e-4 on y2).
    const double tolerance = (i == 1 ? 1e-3 : 1e-4) * std::abs(reference[i]);
    EXPECT_NEAR(fresh->State()[i], reference[i], tolerance) << "component " << i;
    EXPECT_NEAR(kept->State()[i], reference[i], tolerance) << "component " << i;
  }
  EXPECT_LT(kept->Stats().jacobian_evaluations, fresh->Stats().jacobian_evaluations);
  std::cout << "[jacobian] Robertson to t = 40: " << fresh->Stats().jacobian_evaluations
            << " Jacobians in " << fresh->Stats().steps << " steps at CVODE's default, "
            << kept->Stats().jacobian_evaluations << " in " << kept->Stats().steps
            << " when kept up to 400 steps\n";
}

}  // namespace
}  // namespace recap::integrators::test
