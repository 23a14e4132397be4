// The state derivative allocates no heap memory: every allocation of this binary (malloc,
// which Eigen uses, and operator new) is counted while it runs (allocation_counter.h).
#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "recap/dynamics/system.h"
#include "test_models.h"

namespace recap::dynamics {
namespace {

TEST(NoAllocation, StateDerivativeAllocatesNothing) {
  std::mt19937_64 rng(1);
  Model m = PaperSimulationModel();
  const Eigen::VectorXd x = testing::RandomStateInContact(m, rng, 1e-3);
  const Eigen::VectorXd tau = testing::RandomVector(6, 10.0, rng);
  const Eigen::VectorXd rate = testing::RandomVector(6, 0.1, rng);
  Eigen::VectorXd xdot(x.size());
  SystemData<double> data(m.robot);
  TipJacobians<double> tips;
  const test_support::AllocationCount count;
  for (int i = 0; i < 10; ++i) {
    EvaluateSystem(m, {true, i % 2 == 0}, x, data);
    ComputeTipJacobians(m.robot, data.robot, tips);
    ComputeStateDerivative(m, tau, rate, data, xdot);
    const auto balance = ComputeBalance(m, data);
    ASSERT_TRUE(std::isfinite(balance.kinetic_energy));
  }
  EXPECT_EQ(count.Since(), 0);
  // The counter itself works, for operator new and for Eigen's heap arrays (std::malloc).
  int* volatile probe = new int(3);
  EXPECT_GT(count.Since(), 0);
  delete probe;
  if (test_support::CountsMalloc()) {
    const test_support::AllocationCount eigen;
    const Eigen::VectorXd v = Eigen::VectorXd::Constant(x.size(), 2.0) + x;
    const long seen = eigen.Since();
    EXPECT_TRUE(std::isfinite(v.sum()));
    EXPECT_EQ(seen, 1);
  }
}

}  // namespace
}  // namespace recap::dynamics
