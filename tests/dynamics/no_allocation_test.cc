// The state derivative allocates no heap memory: every operator new in this binary is
// counted while it runs.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "recap/dynamics/system.h"
#include "test_models.h"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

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
  const long before = g_allocations.load();
  for (int i = 0; i < 10; ++i) {
    EvaluateSystem(m, {true, i % 2 == 0}, x, data);
    ComputeTipJacobians(m.robot, data.robot, tips);
    ComputeStateDerivative(m, tau, rate, data, xdot);
    const auto balance = ComputeBalance(m, data);
    ASSERT_TRUE(std::isfinite(balance.kinetic_energy));
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  // The counter itself works.
  auto* probe = new int(3);
  EXPECT_GT(g_allocations.load() - before, 0);
  delete probe;
}

}  // namespace
}  // namespace recap::dynamics
