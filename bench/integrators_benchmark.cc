// Cost of one ball-wall contact (approach, onset, release, return flight: two events and two
// restarts) with each integrator, and of the stiff Robertson problem. Counters report the
// integrator's own statistics so that time per Rhs call can be read off.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "recap/integrators/integrator.h"

namespace recap::integrators {
namespace {

// The contact problem of tests/integrators/integrators_test.cc (m = 1, K = 1e4, C = 20).
class BenchContact : public OdeSystem {
 public:
  int Size() const override { return 2; }
  int Rhs(double, std::span<const double> x, std::span<double> xdot) override {
    xdot[0] = x[1];
    xdot[1] = in_contact ? -(1e4 * (x[0] - 0.1) + 20.0 * x[1]) : -2.0 * x[1];
    return 0;
  }
  int NumEvents() const override { return 1; }
  void Events(double, std::span<const double> x, std::span<double> g) override {
    g[0] = x[0] - 0.1;
  }
  EventDirection Direction(int) const override {
    return in_contact ? EventDirection::kFalling : EventDirection::kRising;
  }
  bool in_contact = false;
};

class BenchRobertson : public OdeSystem {
 public:
  int Size() const override { return 3; }
  int Rhs(double, std::span<const double> y, std::span<double> ydot) override {
    ydot[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
    ydot[2] = 3e7 * y[1] * y[1];
    ydot[1] = -ydot[0] - ydot[2];
    return 0;
  }
};

IntegratorOptions Options(IntegratorKind kind) {
  IntegratorOptions options;
  options.kind = kind;
  options.rtol = 1e-10;
  options.atol = 1e-12;
  options.rk4_step = 1e-4;
  return options;
}

void ReportStats(benchmark::State& state, const IntegratorStats& stats) {
  state.counters["steps"] = static_cast<double>(stats.steps);
  state.counters["rhs"] = static_cast<double>(stats.rhs_evaluations);
  state.counters["jac"] = static_cast<double>(stats.jacobian_evaluations);
}

void BM_ContactCycle(benchmark::State& state) {
  const auto kind = static_cast<IntegratorKind>(state.range(0));
  auto integrator = MakeIntegrator(Options(kind));
  BenchContact system;
  std::vector<double> x(2);
  for (auto _ : state) {
    system.in_contact = false;
    const double x0[2] = {0.0, 1.0};
    integrator->Initialize(system, 0.0, x0);
    while (integrator->Time() < 0.3) {
      const AdvanceResult r = integrator->Advance(0.3, 0.3);
      if (r.status == AdvanceStatus::kFailure) {
        state.SkipWithError(r.message.c_str());
        break;
      }
      if (r.status == AdvanceStatus::kEvent) {
        system.in_contact = !system.in_contact;
        x.assign(integrator->State().begin(), integrator->State().end());
        integrator->Restart(integrator->Time(), x);
      }
    }
    benchmark::DoNotOptimize(integrator->State().data());
  }
  state.SetLabel(ToString(kind));
  ReportStats(state, integrator->Stats());
}
BENCHMARK(BM_ContactCycle)
    ->Arg(static_cast<int>(IntegratorKind::kCvodeBdf))
    ->Arg(static_cast<int>(IntegratorKind::kArkodeErk))
    ->Arg(static_cast<int>(IntegratorKind::kRk4))
    ->Unit(benchmark::kMicrosecond);

void BM_RobertsonCvode(benchmark::State& state) {
  IntegratorOptions options = Options(IntegratorKind::kCvodeBdf);
  options.rtol = 1e-6;
  options.atol = 1e-10;
  auto integrator = MakeIntegrator(options);
  BenchRobertson system;
  for (auto _ : state) {
    const double y0[3] = {1.0, 0.0, 0.0};
    integrator->Initialize(system, 0.0, y0);
    benchmark::DoNotOptimize(integrator->Advance(40.0, 40.0));
  }
  ReportStats(state, integrator->Stats());
}
BENCHMARK(BM_RobertsonCvode)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace recap::integrators
