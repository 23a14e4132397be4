// The integration hot path allocates nothing (Drake's limit-malloc test in miniature): after
// set-up, Advance calls that report no event make no C++ heap allocation. This binary replaces
// the global operator new to count; SUNDIALS' own malloc is set-up only.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <ostream>
#include <vector>

#include "recap/integrators/integrator.h"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};

void* CountedAllocate(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return CountedAllocate(size); }
void* operator new[](std::size_t size) { return CountedAllocate(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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

TEST(AllocationCounterTest, SeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  auto* p = new std::vector<double>(16);
  g_counting = false;
  delete p;
  EXPECT_EQ(g_allocations.load(), 2);  // the vector object and its buffer
}

}  // namespace

// Readable test names in CTest ("GetParam() = cvode").
void PrintTo(IntegratorKind kind, std::ostream* out) { *out << ToString(kind); }

namespace {

class AllocationTest : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(AllocationTest, AdvanceWithoutEventsDoesNotAllocate) {
  IntegratorOptions options;
  options.kind = GetParam();
  auto integrator = MakeIntegrator(options);
  QuietOscillator system;
  const double x0[2] = {1.0, 0.0};
  integrator->Initialize(system, 0.0, x0);
  ASSERT_EQ(integrator->Advance(0.1, 10.0).status, AdvanceStatus::kOk);

  g_allocations = 0;
  g_counting = true;
  bool all_ok = true;
  for (int k = 2; k <= 50; ++k) {
    all_ok = all_ok && integrator->Advance(0.1 * k, 10.0).status == AdvanceStatus::kOk;
  }
  g_counting = false;
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(g_allocations.load(), 0);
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
