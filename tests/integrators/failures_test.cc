// Failures: always a status with a message, never an abort, an exception or stderr noise.
#include "integrator_test_support.h"

namespace recap::integrators::test {
namespace {

TYPED_TEST_SUITE(IntegratorTest, Implementations, TraitsName);

// Integrates the decay to t = 2 with `options`; the run must fail. Prints the message.
template <typename Traits>
AdvanceResult DecayFailure(FailingDecay& system, const IntegratorOptions& options,
                           std::unique_ptr<Integrator>& integrator) {
  integrator = MakeIntegrator(options);
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  std::cout << "[failure] " << Traits::kName << ": " << r.message << "\n";
  return r;
}

// ---------------------------------------------------------------------------------------------
// Failures: always a status with a message, never an abort, an exception or stderr noise.

TYPED_TEST(IntegratorTest, RecoverableRhsFailureIsRetriedWithASmallerStep) {
  FailingDecay system;
  system.recoverable_budget = 3;
  auto integrator = MakeIntegrator(TypeParam::WithTolerance(1e-8));
  const double x0[1] = {1.0};
  integrator->Initialize(system, 0.0, x0);
  const AdvanceResult r = integrator->Advance(2.0, 2.0);
  EXPECT_GT(system.rejections, 0);
  if constexpr (TypeParam::kRetriesRecoverableRhsFailure) {
    ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
    EXPECT_EQ(system.rejections, 3);
    EXPECT_NEAR(integrator->State()[0], std::exp(-2.0), 1e-6);
  } else {
    ASSERT_EQ(r.status, AdvanceStatus::kFailure);
    std::cout << "[failure] " << TypeParam::kName << ": " << r.message << "\n";
    EXPECT_FALSE(r.message.empty());
    EXPECT_LE(integrator->Time(), 0.5);
  }
}

TYPED_TEST(IntegratorTest, UnrecoverableRhsFailureStopsWithAMessage) {
  FailingDecay system;
  system.code = -7;
  std::unique_ptr<Integrator> integrator;
  const AdvanceResult r =
      DecayFailure<TypeParam>(system, TypeParam::WithTolerance(1e-8), integrator);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("OdeSystem::Rhs returned -7"), std::string::npos) << r.message;
  EXPECT_LE(integrator->Time(), 0.5);
  EXPECT_NEAR(integrator->State()[0], std::exp(-integrator->Time()), 1e-6);
}

TYPED_TEST(IntegratorTest, ExceptionFromRhsBecomesAFailureNotAnUnwindThroughC) {
  FailingDecay system;
  system.throw_instead = true;
  std::unique_ptr<Integrator> integrator;
  const AdvanceResult r =
      DecayFailure<TypeParam>(system, TypeParam::WithTolerance(1e-8), integrator);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("contact solver exploded"), std::string::npos) << r.message;
}

TYPED_TEST(IntegratorTest, NonFiniteDerivativeEndsInFailure) {
  FailingDecay system;
  system.nan_instead = true;
  IntegratorOptions options = TypeParam::WithTolerance(1e-8);
  options.max_steps = 10000;
  std::unique_ptr<Integrator> integrator;
  const AdvanceResult r = DecayFailure<TypeParam>(system, options, integrator);
  ASSERT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_FALSE(r.message.empty());
  EXPECT_TRUE(std::isfinite(integrator->State()[0]));
}

TYPED_TEST(IntegratorTest, RejectsTimeGoingBackwardsAndUseBeforeInitialize) {
  auto integrator = MakeIntegrator(TypeParam::Options());
  AdvanceResult r = integrator->Advance(1.0, 1.0);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_FALSE(r.message.empty());

  HarmonicOscillator system(1.0);
  const double x0[2] = {1.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  r = integrator->Advance(1.0, 1.0);
  ASSERT_EQ(r.status, AdvanceStatus::kOk) << r.message;
  r = integrator->Advance(0.5, 1.0);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("before the current time"), std::string::npos) << r.message;
  r = integrator->Advance(2.0, 1.5);
  EXPECT_EQ(r.status, AdvanceStatus::kFailure);
  EXPECT_NE(r.message.find("t_stop"), std::string::npos) << r.message;
  EXPECT_EQ(integrator->Time(), 1.0);

  const double wrong_size[3] = {1.0, 0.0, 0.0};
  EXPECT_THROW(integrator->Initialize(system, 0.0, wrong_size), std::invalid_argument);
}

}  // namespace
}  // namespace recap::integrators::test
