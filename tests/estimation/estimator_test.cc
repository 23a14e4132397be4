// Fits to logs of the paper's simulation, whose truth is known (MODEL.md 7.1): m_t = 50 kg,
// I_t = 3.0625 kg m^2, mu = 0.1.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "recap/estimation/estimate_io.h"
#include "recap/estimation/estimator.h"
#include "recap/planner/observation_log.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::estimation {
namespace {

constexpr double kDeg = M_PI / 180.0;

const planner::Scenario& PaperScenario100Hz() {
  static const planner::Scenario s = [] {
    planner::Scenario sc = planner::PaperSimulationScenario();
    sc.run.output_rate = 100.0;
    return sc;
  }();
  return s;
}

const planner::RunResult& PaperRun() {
  static const planner::RunResult r = planner::Simulate(PaperScenario100Hz());
  return r;
}

ObservationLog MakeLog(double sigma_position, double sigma_angle, std::uint64_t seed) {
  planner::ObservationOptions o;
  o.rate_hz = 100.0;
  o.noise_position = sigma_position;
  o.noise_angle = sigma_angle;
  o.seed = seed;
  ObservationLog log =
      ParseObservationCsv(planner::ObservationCsv(PaperRun(), PaperScenario100Hz(), o));
  ApplySidecar(planner::ObservationSidecar(PaperScenario100Hz(), o), &log.meta);
  return log;
}

void Print(const char* what, const EstimationResult& r) {
  std::cout << what << ": " << r.windows.size() << " windows, " << r.iterations
            << " iterations, " << r.wall_time << " s, sigma " << r.sigma_position << " m "
            << r.sigma_angle << " rad (" << r.sigma_source << ")\n"
            << EstimateMarkdown(r);
  for (const auto& n : r.notes) std::cout << "note: " << n << "\n";
}

TEST(Estimate, NoiseFreeLogRecoversMassInertiaAndFrictionWithinHalfAPercent) {
  ASSERT_EQ(PaperRun().outcome, planner::Outcome::kCaptured);
  const EstimationResult r = Estimate(MakeLog(0, 0, 1), EstimationOptions{});
  Print("noise-free", r);
  ASSERT_EQ(r.parameters.size(), 3u);
  const double truth[] = {50.0, 3.0625, 0.1};
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(r.parameters[i].identifiable) << r.parameters[i].reason;
    EXPECT_NEAR(r.parameters[i].value, truth[i], 0.005 * truth[i]) << i;
  }
}

}  // namespace
}  // namespace recap::estimation
