// The integration hot path allocates nothing (Drake's limit-malloc test in miniature): after
// set-up, Advance calls that report no event make no C++ heap allocation, and no allocation
// at all (malloc included: SUNDIALS') with the system's own Jacobian. CVODE's
// difference-quotient Jacobian (SUNDIALS 6's cvLsDenseDQJac) clones an empty N_Vector, three
// small mallocs, on every Jacobian update: only its C++ allocations are checked. This binary
// links the counting allocator (allocation_counter.h).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <ostream>
#include <utility>
#include <vector>

#include "allocation_counter.h"
#include "recap/integrators/integrator.h"

namespace recap::integrators {
namespace {

// q'' = -q with an event function that never reaches zero, so root finding runs every step.
class QuietOscillator : public OdeSystem {
 public:
  int Size() const override { return 2; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    xdot[0] = x[1];
    xdot[1] = -x[0];
    return 0;
  }
  int NumEvents() const override { return 1; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    g[0] = 10.0 - x[0];
  }
};

// The same with its exact Jacobian, which CVODE then uses.
class QuietOscillatorWithJacobian : public QuietOscillator {
 public:
  bool HasJacobian() const override { return true; }
  int Jacobian(double, std::span<const double>, Eigen::Ref<Eigen::MatrixXd> J) override {
    J(0, 1) = 1.0;
    J(1, 0) = -1.0;
    return 0;
  }
};

// Allocations over 49 Advance calls of `system` after the first: {all, operator new only}.
std::pair<long, long> AllocationsOfAdvance(IntegratorKind kind, OdeSystem& system) {
  IntegratorOptions options;
  options.kind = kind;
  auto integrator = MakeIntegrator(options);
  const double x0[2] = {1.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  EXPECT_EQ(integrator->Advance(0.1, 10.0).status, AdvanceStatus::kOk);

  const test_support::AllocationCount count;
  bool all_ok = true;
  for (int k = 2; k <= 50; ++k) {
    all_ok = all_ok && integrator->Advance(0.1 * k, 10.0).status == AdvanceStatus::kOk;
  }
  const std::pair<long, long> seen{count.Since(), count.NewSince()};
  EXPECT_TRUE(all_ok);
  return seen;
}

TEST(AllocationCounterTest, SeesAllocations) {
  const test_support::AllocationCount count;
  std::vector<double>* volatile p = new std::vector<double>(16);
  const long seen = count.Since(), news = count.NewSince();
  delete p;
  EXPECT_EQ(seen, 2);  // the vector object and its buffer
  EXPECT_EQ(news, 2);
  if (test_support::CountsMalloc()) {
    const test_support::AllocationCount c_heap;
    void* volatile q = std::malloc(8);
    const long seen_malloc = c_heap.Since(), news_malloc = c_heap.NewSince();
    std::free(q);
    EXPECT_EQ(seen_malloc, 1);
    EXPECT_EQ(news_malloc, 0);
  }
}

}  // namespace

// Readable test names in CTest ("GetParam() = cvode").
void PrintTo(IntegratorKind kind, std::ostream* out) { *out << ToString(kind); }

namespace {

class AllocationTest : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(AllocationTest, AdvanceWithoutEventsDoesNotAllocate) {
  QuietOscillator system;
  const auto [all, news] = AllocationsOfAdvance(GetParam(), system);
  EXPECT_EQ(news, 0);
  // Only CVODE forms a Jacobian, by difference quotients here (see the top).
  if (GetParam() != IntegratorKind::kCvodeBdf) {
    EXPECT_EQ(all, 0);
  }
}

TEST_P(AllocationTest, AdvanceWithTheSystemJacobianAllocatesNothingAtAll) {
  QuietOscillatorWithJacobian system;
  const auto [all, news] = AllocationsOfAdvance(GetParam(), system);
  EXPECT_EQ(news, 0);
  EXPECT_EQ(all, 0);
}

INSTANTIATE_TEST_SUITE_P(AllIntegrators, AllocationTest,
                         ::testing::Values(IntegratorKind::kCvodeBdf, IntegratorKind::kArkodeErk,
                                           IntegratorKind::kRk4),
                         [](const ::testing::TestParamInfo<IntegratorKind>& info) {
                           switch (info.param) {
                             case IntegratorKind::kCvodeBdf:
                               return std::string("Cvode");
                             case IntegratorKind::kArkodeErk:
                               return std::string("ArkodeErk");
                             case IntegratorKind::kRk4:
                               return std::string("Rk4");
                           }
                           return std::string("Unknown");
                         });

}  // namespace
}  // namespace recap::integrators
